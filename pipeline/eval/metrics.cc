#include "pipeline/eval/metrics.h"

#include <algorithm>
#include <cmath>

namespace cpsim {

Keypoints2 NormalizeKeypoints(const Keypoints2& px, int width, int height) {
  Keypoints2 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = Vec2(px[i].x() / width, px[i].y() / height);
  return out;
}

double Error2d(const Keypoints2& pred_norm, const Keypoints2& gt_norm) {
  double sum = 0.0;
  for (int i = 1; i < kNumKeypoints; ++i) sum += (pred_norm[i] - gt_norm[i]).norm();
  return sum / kNumVertices;
}

double CornerDistance(const Keypoints2& a_norm, const Keypoints2& b_norm) {
  double sum = 0.0;
  for (int i = 1; i < kNumKeypoints; ++i) sum += (a_norm[i] - b_norm[i]).squaredNorm();
  return std::sqrt(sum);
}

Keypoints3 RotateKeypointsAboutUp(const Keypoints3& kps, double angle_rad) {
  const Vec3 axis = kps[3] - kps[1];
  const double n = axis.norm();
  if (!(n > 0.0)) return kps;
  const Eigen::AngleAxisd rot(angle_rad, axis / n);
  const Mat3 r = rot.toRotationMatrix();
  Keypoints3 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = r * (kps[i] - kps[0]) + kps[0];
  return out;
}

SymmetricError2d MinError2dOverGtRotations(const Keypoints2& pred_norm, const Keypoints2& gt_norm,
                                           const Keypoints3& gt_cam, const Intrinsics& intrinsics,
                                           int rotations) {
  SymmetricError2d best;
  best.error = Error2d(pred_norm, gt_norm);
  for (int i = 1; i < rotations; ++i) {
    const double angle = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(rotations);
    const Keypoints3 rotated = RotateKeypointsAboutUp(gt_cam, angle);
    bool in_front = true;
    for (int k = 1; k < kNumKeypoints; ++k) in_front = in_front && rotated[k].z() > 0.0;
    if (!in_front) continue;
    const Keypoints2 proj =
        NormalizeKeypoints(ProjectKeypoints(intrinsics, rotated), intrinsics.width, intrinsics.height);
    const double e = Error2d(pred_norm, proj);
    if (e < best.error) {
      best.error = e;
      best.best_index = i;
    }
  }
  return best;
}

Vec3 CameraPositionInBox(const Rigid3& cam_from_box) {
  return cam_from_box.rotation.conjugate() * (-cam_from_box.translation);
}

Viewpoint ComputeViewpoint(const Rigid3& cam_from_box) {
  const Vec3 c = CameraPositionInBox(cam_from_box);
  Viewpoint v;
  v.azimuth_deg = std::atan2(c.z(), c.x()) * 180.0 / M_PI;
  v.elevation_deg = std::atan2(c.y(), std::hypot(c.x(), c.z())) * 180.0 / M_PI;
  return v;
}

double AzimuthErrorDeg(double a, double b) {
  double e = std::abs(a - b);
  if (e > 180.0) e = 360.0 - e;
  return e;
}

ViewpointError ComputeViewpointError(const Rigid3& pred, const Rigid3& gt) {
  const Viewpoint p = ComputeViewpoint(pred), g = ComputeViewpoint(gt);
  ViewpointError e;
  e.azimuth_deg = AzimuthErrorDeg(p.azimuth_deg, g.azimuth_deg);
  e.elevation_deg = std::abs(p.elevation_deg - g.elevation_deg);
  return e;
}

double RelativeDimsError(const Vec3& pred_dims, const Vec3& gt_dims) {
  const Vec3 rp = pred_dims / pred_dims.y();
  const Vec3 rg = gt_dims / gt_dims.y();
  double e = 0.0;
  for (int k = 0; k < 3; ++k) e += std::abs(rp[k] - rg[k]) / rg[k];
  return e;
}

double MetricScaleError(const Vec3& pred_dims, const Vec3& gt_dims) {
  return std::abs(pred_dims.y() - gt_dims.y()) / gt_dims.y();
}

double AddError(const Keypoints3& pred, const Keypoints3& gt) {
  double s = 0.0;
  for (int i = 0; i < kNumKeypoints; ++i) s += (pred[i] - gt[i]).norm();
  return s / kNumKeypoints;
}

double AddSError(const Keypoints3& pred, const Keypoints3& gt) {
  double s = 0.0;
  for (int i = 0; i < kNumKeypoints; ++i) {
    double best = (pred[i] - gt[0]).norm();
    for (int j = 1; j < kNumKeypoints; ++j) best = std::min(best, (pred[i] - gt[j]).norm());
    s += best;
  }
  return s / kNumKeypoints;
}

}  // namespace cpsim
