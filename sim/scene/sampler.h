// The frame sampler: SceneSpec x seed x frame index -> SceneInstance
// (docs/scene-format.md "Sampling").
//
// SampleFrame is a pure function of its arguments: no clock, no global state,
// no I/O (assets are loaded with the spec). Every random draw comes from
// Rng(SeedFor(seed, purpose, {HashString(category), key, ids...})) with a
// distinct purpose per aspect, so that changing one option changes only what
// depends on it (more lights do not change the shapes; a different camera range
// does not change the materials):
//   "target_shape"      {key, target index}       shape parameters of each target
//   "target_layout"     {key}                     yaws, gaps, depth offsets of the targets
//   "camera"            {key}                     viewpoint (orbit) or trajectory (sequence)
//   "distractor_count"  {key}                     number of distractors
//   "distractor_shape"  {key, distractor index}   kind, category or primitive, size, shape
//   "distractor_layout" {key, distractor index}   placement attempts
//   "materials"         {key, object id, slot}    one material per object slot
//   "background"        {key, 0 ground | 1 backdrop}  background materials and backdrop distance
//   "lights"            {key}                     lights
//   "environment"       {key}                     environment
//   "render"            {frame index}             per-frame noise and blur
// The target category's hash decorrelates scenes of different categories that
// share a seed. key = frame index for camera mode orbit; for mode sequence,
// key = sequence index = floor(frame index / frames) for everything but
// "render", and the camera of frame k of a sequence is a smooth function of
// t = k / (frames - 1).
//
// Placement, in the world frame (y up, ground y = 0):
//  - target 0 (the primary target) stands at the origin: world_from_object =
//    (yaw about y, (0, dims.y / 2, 0)); targets 1.. stand beside it, alternately
//    right and left of the view direction, at lateral distances that keep their
//    horizontal circumscribed circles `gap` apart (so they never intersect), and
//    shifted along the view direction by depth_offset;
//  - the camera looks at the primary target's cuboid centre from azimuth/elevation
//    (in that target's frame, the viewpoint convention of docs/reference.md#metrics), rotated so that centre
//    projects at the image centre plus a jitter, at the distance where the projected
//    cuboid's height (max - min row of the 8 projected corners) is height_fraction of
//    the image height (bisection on the distance, relative tolerance 1e-12);
//  - distractors (other categories scaled to height_fraction x the primary target's
//    height, or plain primitives) are placed in front of the target (between it and
//    the camera, offset sideways) or around it; a placement is rejected if its cuboid
//    overlaps another object's cuboid, if a camera position lies within `clearance`
//    of it, or if its projected box covers more than max_occlusion of the primary
//    target's projected box in any frame of the sequence; after `attempts` rejections
//    the distractor is dropped (SampleReport counts it);
//  - every object rests on the ground plane: the bottom of its cuboid is at y = 0,
//    supporting_plane = the ground plane; cuboids never overlap (OrientedBoxesOverlap).
#pragma once

#include <cstdint>
#include <vector>

#include "sim/scene/scene_instance.h"
#include "sim/scene/scene_spec.h"

namespace cpsim::sim {

// What happened while sampling one frame (for tests, logs and dataset manifests).
struct SampleReport {
  int targets_requested = 0;
  int targets_placed = 0;  // < requested when a target could not be placed clear of the cameras
  int distractors_requested = 0;
  int distractors_placed = 0;  // < requested when placements were rejected `attempts` times
  bool camera_exact = true;    // false if the requested height fraction was unreachable (the camera
                               // then sits at the closest allowed distance)
  double azimuth_deg = 0.0;    // viewpoint of the primary target (docs/reference.md#metrics convention)
  double elevation_deg = 0.0;
  double height_fraction = 0.0;  // achieved projected height / image height of the primary target
  double requested_height_fraction = 0.0;
};

struct SampledFrame {
  SceneInstance scene;
  SampleReport report;
};

// The frame `frame_index` (>= 0) of `spec` with `seed` (the spec's own seed is
// only a default for callers). Throws InputError for a negative frame index or a
// spec that fails Check().
SceneInstance SampleFrame(const SceneSpec& spec, std::uint64_t seed, long long frame_index);
// The same frame with its report.
SampledFrame SampleFrameWithReport(const SceneSpec& spec, std::uint64_t seed, long long frame_index);

// Projected height fraction of a box in a camera (OpenCV; +inf if a corner is
// within 1 mm of the camera plane or behind it): (max v - min v) / height over the
// 8 projected corners.
double ProjectedHeightFraction(const Intrinsics& intrinsics, const Rigid3& cam_from_world,
                               const Rigid3& world_from_box, const Vec3& dims);

// Every field of a SceneInstance as JSON (17 significant digits, so equal dumps
// mean equal scenes up to shared assets, which appear by size only). For
// inspection and determinism checks; not a format cpsim reads back.
OrderedJson SceneInstanceToJson(const SceneInstance& scene);

// Viewpoint of a camera centre in a box frame (docs/reference.md#metrics): azimuth atan2(z, x) and
// elevation atan2(y, hypot(x, z)) of the camera position in the box frame, degrees.
Vec2 ViewpointDegrees(const Rigid3& cam_from_world, const Rigid3& world_from_box);

}  // namespace cpsim::sim
