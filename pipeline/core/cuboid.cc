#include "pipeline/core/cuboid.h"

#include <sstream>

#include <Eigen/SVD>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"

namespace cpsim {

Keypoints3 CuboidKeypoints(const Vec3& dims) {
  Keypoints3 kps;
  kps[0] = Vec3::Zero();
  for (int xs = 0; xs < 2; ++xs) {
    for (int ys = 0; ys < 2; ++ys) {
      for (int zs = 0; zs < 2; ++zs) {
        const int i = CornerKeypointIndex(xs == 1, ys == 1, zs == 1);
        kps[i] =
            Vec3((xs ? 0.5 : -0.5) * dims.x(), (ys ? 0.5 : -0.5) * dims.y(), (zs ? 0.5 : -0.5) * dims.z());
      }
    }
  }
  return kps;
}

Keypoints3 UnitCuboidKeypoints() { return CuboidKeypoints(Vec3::Ones()); }

Vec3 RelativeDims(const Vec3& dims) {
  CPSIM_CHECK(dims.y() > 0.0, "RelativeDims: non-positive height");
  return {dims.x() / dims.y(), 1.0, dims.z() / dims.y()};
}

Keypoints3 Box3::Keypoints() const { return TransformKeypoints(target_from_box, CuboidKeypoints(dims)); }

std::string Box3::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "Box3(" << target_from_box.ToString() << ", dims=[" << dims.x() << ", " << dims.y() << ", "
     << dims.z() << "])";
  return os.str();
}

Keypoints3 TransformKeypoints(const Rigid3& target_from_source, const Keypoints3& kps) {
  Keypoints3 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = target_from_source * kps[i];
  return out;
}

Keypoints2 ProjectKeypoints(const Intrinsics& intrinsics, const Keypoints3& kps_cam) {
  Keypoints2 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = intrinsics.Project(kps_cam[i]);
  return out;
}

Box3 FitBox(const Keypoints3& kps) {
  Box3 box;
  for (int axis = 0; axis < 3; ++axis) {
    double sum = 0.0;
    for (int e = 0; e < 4; ++e) {
      const auto& edge = kCuboidEdges[4 * axis + e];
      sum += (kps[edge[1]] - kps[edge[0]]).norm();
    }
    box.dims[axis] = sum / 4.0;
  }
  const Keypoints3 canonical = CuboidKeypoints(box.dims);
  Vec3 mean_src = Vec3::Zero();
  Vec3 mean_dst = Vec3::Zero();
  for (int i = 0; i < kNumKeypoints; ++i) {
    mean_src += canonical[i];
    mean_dst += kps[i];
  }
  mean_src /= kNumKeypoints;
  mean_dst /= kNumKeypoints;
  Mat3 cov = Mat3::Zero();
  for (int i = 0; i < kNumKeypoints; ++i) {
    cov += (kps[i] - mean_dst) * (canonical[i] - mean_src).transpose();
  }
  Eigen::JacobiSVD<Mat3> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1.0;
  const Mat3 r = svd.matrixU() * d * svd.matrixV().transpose();
  box.target_from_box = Rigid3(r, mean_dst - r * mean_src);
  return box;
}

}  // namespace cpsim
