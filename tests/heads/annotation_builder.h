// Hand-made ground truth for the heads and decode tests: known boxes projected
// with known intrinsics (no renderer involved).
#pragma once

#include <cmath>
#include <numbers>

#include "pipeline/core/annotation.h"
#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/rigid3.h"

namespace cpsim::testing {

// Pinhole camera with the principal point at the image centre.
inline Intrinsics MakeIntrinsics(int width, int height, double f) {
  Intrinsics K;
  K.fx = K.fy = f;
  K.cx = 0.5 * (width - 1);
  K.cy = 0.5 * (height - 1);
  K.width = width;
  K.height = height;
  return K;
}

// A box of metric `dims` at camera-frame position `t` (OpenCV), yawed by
// `yaw_deg` about the object's y axis and tilted by `pitch_deg` about the
// camera x axis; keypoints exact; flags: in_image from the geometry, every
// corner supported and unoccluded; fully visible.
inline ObjectAnnotation MakeObject(const Intrinsics& K, const Vec3& t, const Vec3& dims, double yaw_deg,
                                   double pitch_deg, int instance_id) {
  ObjectAnnotation o;
  o.category = "cereal_box";
  o.instance_id = instance_id;
  o.is_target = true;
  // Object +y is up: in the OpenCV camera frame "up" is -y, so flip about x first.
  const Eigen::Quaterniond up_flip = AxisAngle(Vec3::UnitX(), std::numbers::pi);
  const Eigen::Quaterniond q = AxisAngle(Vec3::UnitX(), pitch_deg * std::numbers::pi / 180.0) * up_flip *
                               AxisAngle(Vec3::UnitY(), yaw_deg * std::numbers::pi / 180.0);
  o.cam_from_object = Rigid3(q, t);
  o.dims = dims;
  o.relative_dims = RelativeDims(dims);
  o.keypoints_3d = TransformKeypoints(o.cam_from_object, CuboidKeypoints(dims));
  o.keypoints_2d = ProjectKeypoints(K, o.keypoints_3d);
  for (int i = 0; i < kNumKeypoints; ++i) {
    KeypointFlags& f = o.keypoint_flags[static_cast<size_t>(i)];
    f.in_image =
        o.keypoints_3d[static_cast<size_t>(i)].z() > 0 && K.Contains(o.keypoints_2d[static_cast<size_t>(i)]);
    f.occluded = false;
    f.self_occluded = false;
    f.supported = true;
  }
  o.visible_fraction = 1.0;
  o.truncation_fraction = 0.0;
  return o;
}

inline FrameAnnotation MakeFrame(const Intrinsics& K, std::vector<ObjectAnnotation> objects,
                                 long long frame_index = 0) {
  FrameAnnotation f;
  f.scene = "handmade";
  f.category = "cereal_box";
  f.seed = 7;
  f.frame_index = frame_index;
  f.intrinsics = K;
  f.objects = std::move(objects);
  return f;
}

// One box in the middle of a W x H image, about a third of the image tall.
inline FrameAnnotation OneBoxFrame(int width, int height) {
  const Intrinsics K = MakeIntrinsics(width, height, 0.9 * std::max(width, height));
  return MakeFrame(K, {MakeObject(K, Vec3(0.03, 0.02, 1.6), Vec3(0.30, 0.40, 0.22), 35.0, 25.0, 1)});
}

}  // namespace cpsim::testing
