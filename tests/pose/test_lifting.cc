// Keypoint lifting (docs/reference.md#lifting, "no dim. pred."): NDC convention, exact recovery up
// to scale, cross-check with PnP, failures.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"
#include "pipeline/core/random.h"
#include "pipeline/pose/lifting.h"
#include "pipeline/pose/pnp.h"
#include "tests/pose/pose_test_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::CornerPoints;
using testing::InterleavedPoints;
using testing::RandomBox;
using testing::RandomRelativeDims;
using testing::SyntheticBox;

// Best s minimising sum |s a_i - b_i|^2, and the relative residual |s a - b| / |b|.
double ScaledRelativeError(const Keypoints3& a, const Keypoints3& b) {
  double ab = 0.0;
  double aa = 0.0;
  double bb = 0.0;
  for (int i = 0; i < kNumKeypoints; ++i) {
    ab += a[i].dot(b[i]);
    aa += a[i].squaredNorm();
    bb += b[i].squaredNorm();
  }
  const double s = ab / aa;
  double res = 0.0;
  for (int i = 0; i < kNumKeypoints; ++i) res += (s * a[i] - b[i]).squaredNorm();
  return std::sqrt(res / bb);
}

TEST(Lifting, AlphaRowsAreTheBoxParametrisation) {
  // Independent derivation: with C_0 the centre and C_k = C_0 + half edge vector
  // k (x, y, z), corner (sx, sy, sz) = C_0 + sum_k s_k (C_k - C_0), i.e.
  // alpha = [1 - sx - sy - sz, sx, sy, sz]; the vertex order is docs/reference.md#keypoint-order.
  for (int xs = 0; xs < 2; ++xs) {
    for (int ys = 0; ys < 2; ++ys) {
      for (int zs = 0; zs < 2; ++zs) {
        const int j = CornerKeypointIndex(xs, ys, zs) - 1;
        const double sx = xs ? 1 : -1;
        const double sy = ys ? 1 : -1;
        const double sz = zs ? 1 : -1;
        const std::array<double, 4> expected = {1 - sx - sy - sz, sx, sy, sz};
        EXPECT_EQ(LiftingAlphas()[j], expected) << "vertex " << j;
      }
    }
  }
}

TEST(Lifting, NdcConventionIsConsistentWithCenterPoseProjection) {
  // For OpenGL points in front of the camera: CenterPose's projection rule gives a
  // pixel; CenterPoseNdcFromPixel of that pixel is exactly P X / w, and the
  // lifting's projection equations hold; the pixel equals Intrinsics::Project of
  // the OpenCV point (core's guarantee, cross-checked).
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Mat4 p = CenterPoseProjectionMatrix(k);
  for (int i = 0; i < 100; ++i) {
    Rng rng(SeedFor(20, "test_lifting_ndc", {static_cast<std::uint64_t>(i)}));
    const Vec3 x_cv(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(0.3, 5));
    const Vec3 x_gl = GlFromCvPoint(x_cv);
    const Vec2 px = CenterPoseProject(p, x_gl, k.width, k.height);
    EXPECT_TRUE(testing::VecNear(px, k.Project(x_cv), 1e-9));
    const Eigen::Vector4d clip = p * x_gl.homogeneous();
    const Vec2 ndc = CenterPoseNdcFromPixel(px, k.width, k.height);
    EXPECT_TRUE(testing::VecNear(ndc, Vec2(clip.x() / clip.w(), clip.y() / clip.w()), 1e-12));
    // Rows of m: fx X + (cx + u) Z = 0, fy Y + (cy + v) Z = 0.
    EXPECT_NEAR(p(0, 0) * x_gl.x() + (p(0, 2) + ndc.x()) * x_gl.z(), 0.0, 1e-12);
    EXPECT_NEAR(p(1, 1) * x_gl.y() + (p(1, 2) + ndc.y()) * x_gl.z(), 0.0, 1e-12);
  }
}

TEST(Lifting, ExactKeypointsRecoverTheCuboidUpToScale) {
  // 200 random boxes (random rotation, relative dims in [0.3, 3], height 0.05..2 m):
  // the lifted 9 points equal the true ones after the best scale (relative error
  // ~1e-6 required), the fitted box's relative dims equal the true relative dims,
  // and its pose is the true pose with the translation divided by the true height.
  double max_points = 0.0;
  double max_dims = 0.0;
  double max_angle = 0.0;
  double max_t = 0.0;
  for (int i = 0; i < 200; ++i) {
    Rng rng(SeedFor(21, "test_lifting_exact", {static_cast<std::uint64_t>(i)}));
    const Intrinsics k = Intrinsics::ObjectronPortrait();
    const Vec3 rel = RandomRelativeDims(rng);
    const double height = rng.Uniform(0.05, 2.0);
    const SyntheticBox s = RandomBox(rng, k, rel, height);
    const LiftingResult r = LiftKeypoints(i % 2 ? CornerPoints(s.kps_px) : InterleavedPoints(s.kps_px),
                                          ListVertexIndices(i % 2 ? 8 : 16), k);
    ASSERT_TRUE(r.pose.ok()) << r.pose.ToString();
    EXPECT_EQ(r.pose.method, PoseMethod::kLifting);
    max_points = std::max(max_points, ScaledRelativeError(r.lifted_cam, s.kps_cam));
    max_points = std::max(max_points, ScaledRelativeError(r.pose.keypoints_cam, s.kps_cam));
    max_dims = std::max(max_dims, (r.pose.dims - rel).cwiseAbs().maxCoeff() / rel.maxCoeff());
    max_angle =
        std::max(max_angle, RotationAngle(r.pose.cam_from_object.rotation, s.box.target_from_box.rotation));
    max_t = std::max(max_t, testing::RelativeError(r.pose.cam_from_object.translation,
                                                   s.box.target_from_box.translation / height));
    // The sign rule (docs/reference.md, Keypoint lifting item 3): the raw solution's
    // centre has z < 0 (OpenGL), and the OpenCV points are the raw ones converted
    // and rescaled.
    EXPECT_LT(r.lifted_gl[0].z(), 0.0);
    EXPECT_GT(r.smallest_eigenvalue / r.second_eigenvalue, -1e-12);
    EXPECT_LT(r.smallest_eigenvalue, 1e-12 * r.second_eigenvalue);
    EXPECT_LT(r.pose.rms_reprojection_error_px, 1e-6);
  }
  EXPECT_LT(max_points, 1e-6);
  EXPECT_LT(max_dims, 1e-6);
  EXPECT_LT(max_angle, 1e-6);
  EXPECT_LT(max_t, 1e-6);
  std::printf(
      "lifting, 200 exact boxes: points rel err %.3g, rel dims err %.3g, angle %.3g rad, t rel err %.3g\n",
      max_points, max_dims, max_angle, max_t);
}

TEST(Lifting, AgreesWithPnpGivenTheTrueDims) {
  // Two independent solvers on the same exact points: lifting (no dims) and PnP
  // with the true relative dims give the same unit-height pose.
  for (int i = 0; i < 50; ++i) {
    Rng rng(SeedFor(22, "test_lifting_vs_pnp", {static_cast<std::uint64_t>(i)}));
    const Intrinsics k = Intrinsics::ObjectronPortrait();
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    const LiftingResult l = LiftKeypoints(CornerPoints(s.kps_px), ListVertexIndices(8), k);
    const PoseResult p = SolvePnp(CornerPoints(s.kps_px), ListVertexIndices(8), rel, k);
    ASSERT_TRUE(l.pose.ok() && p.ok());
    EXPECT_TRUE(testing::PosesNear(l.pose.cam_from_object, p.cam_from_object, 1e-6,
                                   1e-6 * p.cam_from_object.translation.norm()));
    EXPECT_TRUE(testing::VecNear(l.pose.dims, p.dims, 1e-6));
  }
}

TEST(Lifting, ProjectionMatrixOverloadWithAnObjectronStyleMatrix) {
  // A landscape projection matrix as stored in CenterPose's JSON (values of the
  // form Objectron writes; near/far rows irrelevant to lifting).
  Mat4 p;
  p << 1.5488815, 0, 0.01502901, 0, 0, 2.0651753, 0.00864917, 0, 0, 0, -0.99999976, -0.001, 0, 0, -1, 0;
  const int w = 600;
  const int h = 800;
  const Intrinsics k = IntrinsicsFromCenterPoseProjection(p, w, h);
  Rng rng(SeedFor(23, "test_lifting_projection"));
  const Vec3 rel(1.67, 1.0, 1.19);  // laptop, docs/reference.md#relative-dims
  const SyntheticBox s = RandomBox(rng, k, rel, 0.25);
  const LiftingResult r = LiftKeypoints(CornerPoints(s.kps_px), ListVertexIndices(8), p, w, h);
  ASSERT_TRUE(r.pose.ok()) << r.pose.ToString();
  EXPECT_TRUE(testing::VecNear(r.pose.dims, rel, 1e-6));
  EXPECT_LT(ScaledRelativeError(r.lifted_cam, s.kps_cam), 1e-6);
}

TEST(Lifting, SixDistinctVerticesSuffice) {
  Rng rng(SeedFor(24, "test_lifting_six"));
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel = RandomRelativeDims(rng);
  const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
  const std::vector<int> v = {0, 1, 3, 4, 6, 7};
  std::vector<Vec2> pts;
  for (int j : v) pts.push_back(s.kps_px[j + 1]);
  const LiftingResult r = LiftKeypoints(pts, v, k);
  ASSERT_TRUE(r.pose.ok()) << r.pose.ToString();
  EXPECT_LT(ScaledRelativeError(r.pose.keypoints_cam, s.kps_cam), 1e-6);
}

TEST(Lifting, FailuresAreStatuses) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(25, "test_lifting_fail"));
  const Vec3 rel(1, 1, 1);
  const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
  std::vector<Vec2> pts = CornerPoints(s.kps_px);
  // Too few: 5 points, or 8 with 3 sentinels.
  EXPECT_EQ(LiftKeypoints({pts.begin(), pts.begin() + 5}, {0, 1, 2, 3, 4}, k).pose.status,
            PoseStatus::kTooFewPoints);
  std::vector<Vec2> sent = pts;
  for (int j = 0; j < 3; ++j) sent[j] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
  const LiftingResult rs = LiftKeypoints(sent, ListVertexIndices(8), k);
  EXPECT_EQ(rs.pose.status, PoseStatus::kTooFewPoints);
  EXPECT_EQ(rs.pose.num_points, 5);
  // Degenerate point sets.
  std::vector<Vec2> line;
  for (int j = 0; j < 8; ++j) line.push_back(Vec2(10 + j, 20 + 2 * j));
  const std::vector<std::vector<Vec2>> bad = {
      line,
      std::vector<Vec2>(8, Vec2(1, 1)),
      {pts[0], pts[1], pts[2], Vec2(std::numeric_limits<double>::quiet_NaN(), 0), pts[4], pts[5], pts[6],
       pts[7]},
      {pts[0], pts[1], pts[2], Vec2(3e7, 0), pts[4], pts[5], pts[6], pts[7]}};
  for (const auto& b : bad) {
    LiftingResult r;
    EXPECT_NO_THROW(r = LiftKeypoints(b, ListVertexIndices(8), k));
    EXPECT_EQ(r.pose.status, PoseStatus::kSolverFailed) << r.pose.message;
    EXPECT_TRUE(r.pose.cam_from_object.IsFinite());
    for (const Vec3& x : r.lifted_cam) EXPECT_TRUE(x.allFinite());
  }
  // Caller errors.
  EXPECT_THROW(LiftKeypoints(pts, {0, 1, 2}, k), InputError);
  LiftingOptions opt;
  opt.min_relative_eigenvalue_gap = -1;
  EXPECT_THROW(LiftKeypoints(pts, ListVertexIndices(8), k, opt), InputError);
}

TEST(Lifting, CornersBehindTheCameraAreRejected) {
  // Centre in front, some corners behind: the exact lifted box straddles the camera plane.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1.0, 1.0, 2.0);
  const Box3 box{Rigid3(AxisAngle(Vec3(0, 1, 0), 0.4), Vec3(0.05, 0.02, 0.6)), rel};
  const Keypoints3 kps = box.Keypoints();
  std::vector<Vec2> pts;
  for (int j = 0; j < kNumVertices; ++j) pts.push_back(k.Project(kps[j + 1]));
  const LiftingResult r = LiftKeypoints(pts, ListVertexIndices(8), k);
  EXPECT_EQ(r.pose.status, PoseStatus::kBehindCamera) << r.pose.ToString();
  LiftingOptions allow;
  allow.require_corners_in_front = false;
  const LiftingResult a = LiftKeypoints(pts, ListVertexIndices(8), k, allow);
  ASSERT_TRUE(a.pose.ok()) << a.pose.ToString();
  EXPECT_LT(ScaledRelativeError(a.pose.keypoints_cam, kps), 1e-6);
}

TEST(Lifting, NoisyKeypointsDegradeGracefully) {
  // Seeded statistical check with 0.5 px noise on the 8 corners of 200 boxes at
  // 1.5..3 heights away: every result is finite; lifting is known to be fragile
  // (CenterPose Table III), so the bound is loose: the median relative-dims error
  // (docs/reference.md#metrics: sum over axes of |r - r_gt| / r_gt) below 0.05 (about 8 times the
  // 0.006 observed), and PnP with the true dims (6 unknowns instead of 11) has a
  // lower median rotation error than lifting.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  std::vector<double> dims_err;
  std::vector<double> lift_angle;
  std::vector<double> pnp_angle;
  for (int i = 0; i < 200; ++i) {
    Rng rng(SeedFor(26, "test_lifting_noise", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0, 1.5, 3.0);
    std::vector<Vec2> pts = CornerPoints(s.kps_px);
    for (Vec2& p : pts) p += 0.5 * Vec2(rng.Normal(), rng.Normal());
    const LiftingResult r = LiftKeypoints(pts, ListVertexIndices(8), k);
    const PoseResult p = SolvePnp(pts, ListVertexIndices(8), rel, k);
    ASSERT_TRUE(r.pose.cam_from_object.IsFinite());
    if (!r.pose.ok() || !p.ok()) {
      dims_err.push_back(1e9);
      continue;
    }
    double e = 0.0;
    for (int a = 0; a < 3; ++a) e += std::abs(r.pose.dims[a] - rel[a]) / rel[a];
    dims_err.push_back(e);
    lift_angle.push_back(RotationAngle(r.pose.cam_from_object.rotation, s.box.target_from_box.rotation));
    pnp_angle.push_back(RotationAngle(p.cam_from_object.rotation, s.box.target_from_box.rotation));
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double md = median(dims_err);
  EXPECT_LT(md, 0.05);
  EXPECT_LT(median(pnp_angle), median(lift_angle));
  std::printf(
      "lifting with 0.5 px noise: median rel-dims error %.4f, median angle %.4f rad (PnP with true dims "
      "%.4f)\n",
      md, median(lift_angle), median(pnp_angle));
}

}  // namespace
}  // namespace cpsim
