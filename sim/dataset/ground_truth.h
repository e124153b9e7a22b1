// Ground truth of one rendered frame (data flow: sim GroundTruth ->
// core::FrameAnnotation), exact by construction: the cuboid comes from the
// primitives' analytic bounds (sim/scene), every flag and fraction from rays
// traced against the same Embree scene that made the image.
//
// Definitions (docs/formats.md):
//   keypoints_3d        the 9 cuboid keypoints, camera frame (OpenCV), metres
//   keypoints_2d        their projections, pixels (core/camera.h convention)
//   in_image            z > 0 and the projection inside the image area
//   occluded            the segment from the camera centre to the keypoint first meets
//                       another object or the background, more than `occlusion_epsilon_m`
//                       before the keypoint
//   self_occluded       ... first meets this object itself
//   supported           the keypoint lies on the object's analytic surface
//                       (distance <= supported_tolerance_m)
//   visible_fraction    visible pixels (instance-id image) / pixels of the object rendered
//                       alone on an unbounded sensor (pixel-centre rays, same as the id pass)
//   truncation_fraction 1 - (pixels of the object alone inside the image) / (pixels alone)
//   bbox_modal          bounds of the pixel centres showing the object (empty if none)
//   bbox_amodal         bounds of the pixel centres of the object alone, unclipped
//   bbox_centerpose     bounds of the 8 projected corners clipped to [0, W-1] x [0, H-1]
#pragma once

#include "pipeline/core/annotation.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

struct GroundTruthOptions {
  // A cuboid corner within this distance of the object's surface is "supported", metres.
  double supported_tolerance_m = 1e-4;
  // A hit closer than this to the keypoint does not occlude it, metres.
  double occlusion_epsilon_m = 1e-4;
  // The alone pass (visible and truncation fractions, bbox_amodal) traces the
  // bounds of the projected cuboid, which hold the whole silhouette when every
  // corner is in front of the camera: exact. Only when a corner is behind the
  // camera (the silhouette is unbounded) or those bounds exceed
  // alone_budget_images image areas is it clipped to a window of
  // alone_region_margin_images image sizes around the image, and the object's
  // visibility_exact is false.
  int alone_region_margin_images = 2;
  int alone_budget_images = 25;  // the cost of the clipped window: (1 + 2 x 2)^2 image areas
};

FrameAnnotation ComputeGroundTruth(const SceneInstance& scene, const RenderScene& render_scene,
                                   const RenderedFrame& frame, const GroundTruthOptions& options = {});

}  // namespace cpsim::sim
