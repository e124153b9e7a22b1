#include "pipeline/pose/lifting.h"

#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"

namespace cpsim {

void LiftingOptions::Check() const {
  points.Check("LiftingOptions");
  if (!(min_relative_eigenvalue_gap >= 0.0 && min_relative_eigenvalue_gap < 1.0)) {
    throw InputError("LiftingOptions", "key 'min_relative_eigenvalue_gap'", "a ratio in [0, 1)");
  }
}

const std::array<std::array<double, 4>, kNumVertices>& LiftingAlphas() {
  static const std::array<std::array<double, 4>, kNumVertices> kAlphas = {{
      {4, -1, -1, -1},
      {2, -1, -1, 1},
      {2, -1, 1, -1},
      {0, -1, 1, 1},
      {2, 1, -1, -1},
      {0, 1, -1, 1},
      {0, 1, 1, -1},
      {-2, 1, 1, 1},
  }};
  return kAlphas;
}

Vec2 CenterPoseNdcFromPixel(const Vec2& px, int width, int height) {
  return {2.0 * px.y() / height - 1.0, 2.0 * px.x() / width - 1.0};
}

LiftingResult LiftKeypoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                            const Intrinsics& intrinsics, const LiftingOptions& options) {
  intrinsics.Check("LiftKeypoints", "intrinsics");
  return LiftKeypoints(points_px, vertex_indices, CenterPoseProjectionMatrix(intrinsics), intrinsics.width,
                       intrinsics.height, options);
}

namespace {

// The 2n x 12 system M c = 0 of the 4 control points c (OpenGL camera frame)
// whose barycentric combinations (LiftingAlphas) project to the points.
Eigen::MatrixXd LiftingSystem(const PreparedPoints& prep, const Mat4& projection, int width, int height) {
  const int n = static_cast<int>(prep.points_px.size());
  const double fx = projection(0, 0);
  const double fy = projection(1, 1);
  const double cx = projection(0, 2);
  const double cy = projection(1, 2);
  const auto& alphas = LiftingAlphas();
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    const Vec2 ndc = CenterPoseNdcFromPixel(prep.points_px[i], width, height);
    const double u = ndc.x();
    const double v = ndc.y();
    const auto& a = alphas[prep.vertex_indices[i]];
    for (int k = 0; k < 4; ++k) {
      m(2 * i, 3 * k) = fx * a[k];
      m(2 * i, 3 * k + 2) = (cx + u) * a[k];
      m(2 * i + 1, 3 * k + 1) = fy * a[k];
      m(2 * i + 1, 3 * k + 2) = (cy + v) * a[k];
    }
  }
  return m;
}

// The 9 keypoints (OpenGL camera frame) of the control points in the null
// vector `v` (12 values, 4 points x 3), signed so that the first point has z <= 0.
Keypoints3 GlKeypointsFromControlPoints(const Eigen::Matrix<double, 12, 1>& v) {
  const auto& alphas = LiftingAlphas();
  Eigen::Matrix<double, 4, 3> c;
  for (int k = 0; k < 4; ++k) {
    for (int d = 0; d < 3; ++d) c(k, d) = v(3 * k + d);
  }
  if (c(0, 2) > 0.0) c = -c;
  Keypoints3 gl;
  gl[0] = c.row(0).transpose();
  for (int j = 0; j < kNumVertices; ++j) {
    Vec3 x = Vec3::Zero();
    for (int k = 0; k < 4; ++k) x += alphas[j][k] * c.row(k).transpose();
    gl[j + 1] = x;
  }
  return gl;
}

}  // namespace

LiftingResult LiftKeypoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                            const Mat4& projection, int width, int height, const LiftingOptions& options) {
  options.Check();
  if (!projection.allFinite()) {
    throw InputError("LiftKeypoints", "key 'projection'", "a finite 4x4 projection matrix");
  }
  const Intrinsics intrinsics = IntrinsicsFromCenterPoseProjection(projection, width, height);
  intrinsics.Check("LiftKeypoints", "projection");

  LiftingResult out;
  const PreparedPoints prep = PreparePoints(points_px, vertex_indices, options.points, 6, 6, "LiftKeypoints");
  if (!prep.ok) {
    out.pose = prep.failure;
    out.pose.method = PoseMethod::kLifting;
    return out;
  }
  const int n = static_cast<int>(prep.points_px.size());
  auto fail = [&](PoseStatus s, const std::string& why) {
    out.pose = PoseFailure(s, why, PoseMethod::kLifting, n);
    out.lifted_cam = ZeroKeypoints3();
    return out;
  };

  const Eigen::MatrixXd m = LiftingSystem(prep, projection, width, height);
  const Eigen::Matrix<double, 12, 12> mtm = m.transpose() * m;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> eig(mtm);
  if (eig.info() != Eigen::Success) return fail(PoseStatus::kSolverFailed, "eigen-decomposition failed");
  out.smallest_eigenvalue = eig.eigenvalues()(0);
  out.second_eigenvalue = eig.eigenvalues()(1);
  const double largest = eig.eigenvalues()(11);
  if (!(out.second_eigenvalue > options.min_relative_eigenvalue_gap * largest)) {
    std::ostringstream os;
    os << "ambiguous lifting: second-smallest eigenvalue " << out.second_eigenvalue << " vs largest "
       << largest;
    return fail(PoseStatus::kSolverFailed, os.str());
  }
  const Keypoints3 gl = GlKeypointsFromControlPoints(eig.eigenvectors().col(0));
  out.lifted_gl = gl;
  Keypoints3 cv;
  for (int i = 0; i < kNumKeypoints; ++i) cv[i] = CvFromGlPoint(gl[i]);

  const Box3 box = FitBox(cv);
  const double h = box.dims.y();
  if (!(std::isfinite(h) && h > 0.0) || !box.dims.allFinite() || !(box.dims.minCoeff() > 0.0)) {
    return fail(PoseStatus::kSolverFailed, "the lifted box is degenerate (a zero or non-finite edge length)");
  }
  for (int i = 0; i < kNumKeypoints; ++i) out.lifted_cam[i] = cv[i] / h;
  out.pose.method = PoseMethod::kLifting;
  out.pose.num_points = n;
  out.pose.cam_from_object = Rigid3(box.target_from_box.rotation, box.target_from_box.translation / h);
  out.pose.dims = box.dims / h;
  FinishPoseResult(intrinsics, prep.points_px, prep.vertex_indices, options.require_corners_in_front,
                   &out.pose);
  if (!out.pose.ok()) out.lifted_cam = ZeroKeypoints3();
  return out;
}

}  // namespace cpsim
