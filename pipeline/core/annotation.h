// Per-frame ground truth: cpsim's own annotation schema ("cpsim-frame", version 1),
// documented field by field in docs/formats.md. Frames: every 3D quantity is in
// the OpenCV camera frame of the frame (x right, y down, z forward), metres;
// every 2D quantity is in pixels with the convention of pipeline/core/camera.h.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

inline constexpr int kAnnotationVersion = 1;

// Rotational symmetry of a category about its object y (up) axis, as used in
// evaluation (docs/reference.md#evaluation), plus the number of rotated copies CenterPose's training
// loss uses (docs/reference.md#training-targets: bottle and cup 12, chair 4, others 1).
struct Symmetry {
  enum class Type { kNone, kContinuousY, kDiscreteY };
  Type type = Type::kNone;
  int order = 1;               // rotations in the discrete group (kDiscreteY), else 1
  int training_rotations = 1;  // CenterPose's training copies

  bool IsSymmetric() const { return type != Type::kNone; }
  // "none", "continuous_y", "discrete_y".
  std::string TypeName() const;
  static Type ParseType(const std::string& name, const JsonPath& at);
};

// Per-keypoint visibility and support flags (exact, from the renderer).
struct KeypointFlags {
  bool in_image = false;       // the projection lies inside the image area and z > 0
  bool occluded = false;       // the line of sight first meets another object
  bool self_occluded = false;  // the line of sight first meets this object itself
  bool supported = false;      // the point lies on this object's surface (within 1e-4 m)
};

struct ObjectAnnotation {
  std::string category;   // one of the Objectron categories ("mug", ...)
  int instance_id = 0;    // >= 1; the value in the instance-id image
  bool is_target = true;  // false for distractors of other categories
  Symmetry symmetry;
  Rigid3 cam_from_object;                      // object (cuboid) frame -> camera frame
  Vec3 dims = Vec3::Ones();                    // metric cuboid size (x, y, z), metres
  Vec3 relative_dims = Vec3::Ones();           // (x/y, 1, z/y)
  Keypoints3 keypoints_3d = ZeroKeypoints3();  // camera frame, metres
  Keypoints2 keypoints_2d = ZeroKeypoints2();  // pixels
  std::array<KeypointFlags, kNumKeypoints> keypoint_flags{};
  double visible_fraction = 0.0;     // visible pixels / pixels of the object rendered alone
  double truncation_fraction = 0.0;  // fraction of the object's silhouette outside the image
  // True when visible_fraction, truncation_fraction and bbox_amodal were computed
  // over the object's whole silhouette on an unbounded sensor (always, unless a
  // cuboid corner is behind the camera or the silhouette's bounds exceed the
  // renderer's budget: then over a window around the image, and false).
  // Optional in files (absent = false: not known to be exact).
  bool visibility_exact = false;
  long long visible_pixels = 0;  // pixels whose instance id is this object
  Box2 bbox_modal;               // bounds of the visible pixels (empty box if none)
  Box2 bbox_amodal;              // bounds of the object rendered alone, clipped to the image
  Box2 bbox_centerpose;          // bounds of the 8 projected corners clipped to the image
                                 // (docs/reference.md#training-targets)
  Plane supporting_plane;        // plane the object rests on, camera frame
  OrderedJson attributes = OrderedJson::object();  // category-specific (hinge angle, mug, ...)
};

struct FrameAnnotation {
  int version = kAnnotationVersion;
  std::string scene;            // scene name (file stem)
  std::string category;         // the scene's target category
  unsigned long long seed = 0;  // scene seed
  long long frame_index = 0;
  long long sequence_index = -1;  // video-like sequences: which sequence, else -1
  Intrinsics intrinsics;          // includes the image size
  Rigid3 cam_from_world;          // world: y up, the ground plane is y = 0
  Plane ground_plane;             // camera frame
  // File names relative to the annotation's folder ("" if not written).
  std::string rgb_file;
  std::string depth_file;
  std::string instance_file;
  std::string normals_file;
  // CRC-32 (pipeline/core/checksum.h) of each image file's bytes as written,
  // by its key in "image" ("rgb", "depth", "instance", "normals"). Optional in
  // files ("image.crc32"): a file without one (an annotation of another tool)
  // is read unchecked; one with one must have exactly those bytes.
  std::map<std::string, std::uint32_t> file_crc32;
  std::vector<ObjectAnnotation> objects;

  // Objects of the target category, in order.
  std::vector<const ObjectAnnotation*> Targets() const;
};

// The file name of image key `key` ("rgb", "depth", "instance", "normals";
// "" if not written). Any other key is a bug (CPSIM_CHECK).
const std::string& ImageFileName(const FrameAnnotation& frame, const std::string& key);

OrderedJson ToJson(const FrameAnnotation& frame);
// Validates every field; throws InputError naming `at.file()` and the key.
// Besides types and ranges (docs/formats.md, "Bounds and consistency"):
//  - bounds: 3D points and translations within +-1e6 m, cuboid sides in (0, 1000] m,
//    2D keypoints and boxes within +-1e15 px (so squares and volumes stay finite);
//  - consistency of the redundant fields, to a relative 1e-4: relative_dims =
//    RelativeDims(dims); keypoints_3d = the cuboid of (cam_from_object, dims) in
//    Objectron order; keypoints_2d = the projection of keypoints_3d with the
//    frame's intrinsics for points with z > 1e-6 (a wrong keypoint order, frame
//    or pixel convention is an error, not a silently wrong metric).
FrameAnnotation FrameAnnotationFromJson(const Json& j, const JsonPath& at);

FrameAnnotation ReadFrameAnnotation(const std::filesystem::path& file);
// Atomic: written under a temporary name, then renamed.
void WriteFrameAnnotation(const std::filesystem::path& file, const FrameAnnotation& frame);

}  // namespace cpsim
