// PnP (docs/reference.md#pnp): exact recovery, solver branches, failures, post-checks.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/random.h"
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

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Every output field of a result is finite (the "never NaN" contract).
::testing::AssertionResult AllFinite(const PoseResult& r) {
  bool ok = r.cam_from_object.IsFinite() && r.dims.allFinite() && std::isfinite(r.scale_factor) &&
            r.reference_center_px.allFinite() && std::isfinite(r.rms_reprojection_error_px) &&
            std::isfinite(r.max_reprojection_error_px);
  for (int i = 0; i < kNumKeypoints; ++i)
    ok = ok && r.keypoints_cam[i].allFinite() && r.keypoints_px[i].allFinite();
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "non-finite field in " << r.ToString();
}

// The pose of the unit-height model that a metric box corresponds to.
Rigid3 UnitHeightPose(const SyntheticBox& s) {
  return Rigid3(s.box.target_from_box.rotation, s.box.target_from_box.translation / s.box.dims.y());
}

struct PoseErrors {
  double max_angle = 0.0;
  double max_rel_translation = 0.0;
};

void Accumulate(const PoseResult& r, const SyntheticBox& s, PoseErrors* e) {
  const Rigid3 truth = UnitHeightPose(s);
  e->max_angle = std::max(e->max_angle, RotationAngle(r.cam_from_object.rotation, truth.rotation));
  e->max_rel_translation = std::max(e->max_rel_translation,
                                    testing::RelativeError(r.cam_from_object.translation, truth.translation));
}

TEST(Pnp, ExactCornersRecoverPoseForManyRandomPoses) {
  // 8 displacement points and the 16-point interleaved list, 200 poses each, two
  // cameras; required tolerance: rotation 1e-6 rad, translation 1e-6 relative.
  Intrinsics landscape;
  landscape.fx = 900;
  landscape.fy = 880;
  landscape.cx = 655.3;
  landscape.cy = 351.9;
  landscape.width = 1280;
  landscape.height = 720;
  PoseErrors e8;
  PoseErrors e16;
  int trial = 0;
  for (const Intrinsics& k : {Intrinsics::ObjectronPortrait(), landscape}) {
    for (int i = 0; i < 200; ++i, ++trial) {
      Rng rng(SeedFor(1, "test_pnp_exact", {static_cast<std::uint64_t>(trial)}));
      const Vec3 rel = RandomRelativeDims(rng);
      const double height = rng.Uniform(0.05, 2.0);
      const SyntheticBox s = RandomBox(rng, k, rel, height);
      const PoseResult r8 = SolvePnp(CornerPoints(s.kps_px), ListVertexIndices(8), rel, k);
      ASSERT_TRUE(r8.ok()) << r8.ToString();
      EXPECT_EQ(r8.method, PoseMethod::kIterative);
      EXPECT_EQ(r8.num_points, 8);
      Accumulate(r8, s, &e8);
      const PoseResult r16 = SolvePnp(InterleavedPoints(s.kps_px), ListVertexIndices(16), rel, k);
      ASSERT_TRUE(r16.ok()) << r16.ToString();
      EXPECT_EQ(r16.num_points, 16);
      Accumulate(r16, s, &e16);
      // Derived outputs agree with the truth (unit-height units) and with each other.
      EXPECT_TRUE(testing::VecNear(r8.dims, rel, 1e-15));
      for (int kp = 0; kp < kNumKeypoints; ++kp) {
        EXPECT_TRUE(testing::VecNear(r8.keypoints_cam[kp], s.kps_cam[kp] / height,
                                     1e-6 * s.kps_cam[0].norm() / height));
        EXPECT_TRUE(testing::VecNear(r8.keypoints_px[kp], s.kps_px[kp], 1e-6));
      }
      EXPECT_LT(r8.rms_reprojection_error_px, 1e-6);
      EXPECT_LT(r16.max_reprojection_error_px, 1e-6);
    }
  }
  EXPECT_LT(e8.max_angle, 1e-6);
  EXPECT_LT(e8.max_rel_translation, 1e-6);
  EXPECT_LT(e16.max_angle, 1e-6);
  EXPECT_LT(e16.max_rel_translation, 1e-6);
  RecordProperty("max_angle_rad_8", std::to_string(e8.max_angle));
  RecordProperty("max_rel_t_8", std::to_string(e8.max_rel_translation));
  RecordProperty("max_angle_rad_16", std::to_string(e16.max_angle));
  RecordProperty("max_rel_t_16", std::to_string(e16.max_rel_translation));
  std::printf("exact PnP, 400 poses: 8 points max angle %.3g rad, max rel t %.3g; 16 points %.3g rad, %.3g\n",
              e8.max_angle, e8.max_rel_translation, e16.max_angle, e16.max_rel_translation);
}

TEST(Pnp, RelativeDimsAreDividedByTheirY) {
  // Any positive multiple of the relative dims describes the same unit-height model.
  Rng rng(SeedFor(2, "test_pnp_dims_y"));
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(0.75, 1.0, 0.25);  // cereal box, docs/reference.md#relative-dims
  const SyntheticBox s = RandomBox(rng, k, rel, 0.3);
  const PoseResult a = SolvePnp(CornerPoints(s.kps_px), ListVertexIndices(8), rel, k);
  const PoseResult b = SolvePnp(CornerPoints(s.kps_px), ListVertexIndices(8), 3.7 * rel, k);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(testing::PosesNear(a.cam_from_object, b.cam_from_object, 1e-9, 1e-9));
  EXPECT_TRUE(testing::VecNear(b.dims, rel, 1e-15));
}

TEST(Pnp, ExplicitVertexIndicesInAnyOrder) {
  // The list rule is the caller's business: a shuffled list with its indices gives the same pose.
  Rng rng(SeedFor(3, "test_pnp_shuffle"));
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel = RandomRelativeDims(rng);
  const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
  const std::vector<int> order = {5, 2, 7, 0, 3, 6, 1, 4};
  std::vector<Vec2> pts;
  for (int j : order) pts.push_back(s.kps_px[j + 1]);
  const PoseResult r = SolvePnp(pts, order, rel, k);
  ASSERT_TRUE(r.ok()) << r.ToString();
  EXPECT_TRUE(testing::PosesNear(r.cam_from_object, UnitHeightPose(s), 1e-6,
                                 1e-6 * s.box.target_from_box.translation.norm()));
}

TEST(Pnp, EpnpBranchWithFourAndFivePoints) {
  // Non-coplanar subsets of fewer than 6 vertices take the few-points branch and
  // are exact on exact input (default solver); 300 poses, 4 and 5 points.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<std::vector<int>> subsets = {{0, 1, 2, 4},    {0, 3, 5, 6},    {1, 2, 4, 7},
                                                 {0, 1, 2, 4, 7}, {0, 3, 5, 6, 7}, {1, 2, 3, 4, 6}};
  PnpOptions reference;
  reference.few_points = FewPointsSolver::kReferenceEpnp;
  double max_angle = 0.0;
  double max_rel_t = 0.0;
  int ref4_bad = 0;
  int ref4 = 0;
  double ref5_max_rel_t = 0.0;
  for (int i = 0; i < 300; ++i) {
    Rng rng(SeedFor(4, "test_pnp_epnp", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    const std::vector<int>& subset = subsets[i % subsets.size()];
    std::vector<Vec2> pts;
    for (int j : subset) pts.push_back(s.kps_px[j + 1]);
    const PoseResult r = SolvePnp(pts, subset, rel, k);
    ASSERT_TRUE(r.ok()) << r.ToString();
    EXPECT_TRUE(r.method == PoseMethod::kEpnp || r.method == PoseMethod::kAp3p) << PoseMethodName(r.method);
    if (subset.size() == 5) {
      EXPECT_EQ(r.method, PoseMethod::kEpnp);
    }
    EXPECT_EQ(r.num_points, static_cast<int>(subset.size()));
    max_angle =
        std::max(max_angle, RotationAngle(r.cam_from_object.rotation, s.box.target_from_box.rotation));
    max_rel_t = std::max(
        max_rel_t, testing::RelativeError(r.cam_from_object.translation, s.box.target_from_box.translation));
    // The reference's plain EPnP: exact with 5 points, unreliable with 4 (docs/pose.md).
    const PoseResult e = SolvePnp(pts, subset, rel, k, reference);
    EXPECT_TRUE(AllFinite(e));
    EXPECT_EQ(e.method, PoseMethod::kEpnp);
    const double e_rel_t =
        e.ok() ? testing::RelativeError(e.cam_from_object.translation, s.box.target_from_box.translation)
               : 1.0;
    if (subset.size() == 4) {
      ++ref4;
      ref4_bad += e_rel_t > 1e-6 ? 1 : 0;
    } else {
      ref5_max_rel_t = std::max(ref5_max_rel_t, e_rel_t);
    }
  }
  EXPECT_LT(max_angle, 1e-6);
  EXPECT_LT(max_rel_t, 1e-6);
  EXPECT_LT(ref5_max_rel_t, 1e-6);
  EXPECT_GT(ref4_bad, ref4 / 2) << "OpenCV's 4-point EPnP was expected to be inexact on most poses";
  std::printf(
      "few-points branch, 300 exact poses: max angle %.3g rad, max rel t %.3g; reference EPnP: "
      "5 points max rel t %.3g, 4 points inexact (> 1e-6) on %d of %d\n",
      max_angle, max_rel_t, ref5_max_rel_t, ref4_bad, ref4);
}

// The docs/pose.md table (3000 poses, ~1 s): run with
//   build-pose/tests/test_pose --gtest_also_run_disabled_tests --gtest_filter='*FewPointsTable*'
TEST(Pnp, DISABLED_FewPointsTable) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<std::vector<int>> subsets = {{0, 1, 2, 4}, {0, 3, 5, 6}, {1, 2, 4, 7}};
  for (double noise : {0.0, 1.0}) {
    for (FewPointsSolver solver : {FewPointsSolver::kReferenceEpnp, FewPointsSolver::kRefinedEpnp}) {
      PnpOptions o;
      o.few_points = solver;
      std::vector<double> e;
      int above_1e6 = 0;
      int above_20 = 0;
      int ap3p = 0;
      std::map<std::string, int> failures;
      for (int i = 0; i < 3000; ++i) {
        Rng rng(SeedFor(99, "fewpts", {static_cast<std::uint64_t>(i)}));
        const Vec3 rel = RandomRelativeDims(rng);
        const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
        const std::vector<int>& sub = subsets[i % 3];
        std::vector<Vec2> p;
        for (int j : sub) p.push_back(s.kps_px[j + 1] + noise * Vec2(rng.Normal(), rng.Normal()));
        const PoseResult r = SolvePnp(p, sub, rel, k, o);
        if (!r.ok()) {
          ++failures[PoseStatusName(r.status)];
          continue;
        }
        ap3p += r.method == PoseMethod::kAp3p ? 1 : 0;
        const double err =
            testing::RelativeError(r.cam_from_object.translation, s.box.target_from_box.translation);
        e.push_back(err);
        above_1e6 += err > 1e-6 ? 1 : 0;
        above_20 += err > 0.2 ? 1 : 0;
      }
      std::sort(e.begin(), e.end());
      std::printf(
          "noise %.0f px, %s: ok %zu, median %.3g, q90 %.3g, max %.3g, >1e-6 %d, >20%% %d, ap3p won %d;",
          noise, solver == FewPointsSolver::kReferenceEpnp ? "reference EPnP" : "refined", e.size(),
          e[e.size() / 2], e[e.size() * 9 / 10], e.back(), above_1e6, above_20, ap3p);
      for (const auto& [name, count] : failures) std::printf(" %s %d", name.c_str(), count);
      std::printf("\n");
    }
  }
}

TEST(Pnp, RefinedFewPointsSolverNeverWorseThanReferenceEpnpUnderNoise) {
  // Seeded: 200 trials of 4 or 5 points with 1 px noise; the refined branch starts
  // from the same EPnP solution and only lowers the reprojection error.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  PnpOptions reference;
  reference.few_points = FewPointsSolver::kReferenceEpnp;
  int worse = 0;
  int compared = 0;
  for (int i = 0; i < 200; ++i) {
    Rng rng(SeedFor(5, "test_pnp_epnp_refine", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    const std::vector<int> subset = i % 2 ? std::vector<int>{0, 1, 2, 4, 7} : std::vector<int>{0, 3, 5, 6};
    std::vector<Vec2> pts;
    for (int j : subset) pts.push_back(s.kps_px[j + 1] + Vec2(rng.Normal(), rng.Normal()));
    const PoseResult a = SolvePnp(pts, subset, rel, k, reference);
    const PoseResult b = SolvePnp(pts, subset, rel, k);
    EXPECT_TRUE(b.ok()) << b.ToString();
    if (!a.ok() || !b.ok()) continue;
    ++compared;
    if (b.rms_reprojection_error_px > a.rms_reprojection_error_px + 1e-9) ++worse;
  }
  EXPECT_EQ(worse, 0);
  EXPECT_GT(compared, 150);
}

TEST(Pnp, LevenbergMarquardtRefinementConvergesAndAgreesWithOpenCv) {
  // (a) Exact points, start 0.1 rad and 10% away: converges to the truth.
  // (b) Noisy points, start at OpenCV ITERATIVE's optimum: an independent LM
  //     agrees on the minimum (pose within 1e-7) and never raises the cost.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  for (int i = 0; i < 50; ++i) {
    Rng rng(SeedFor(13, "test_pnp_lm", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    const Keypoints3 model = CuboidKeypoints(rel);
    std::vector<Vec3> x;
    for (int j = 0; j < kNumVertices; ++j) x.push_back(model[j + 1]);
    const Rigid3 truth = s.box.target_from_box;
    const Rigid3 start(
        AxisAngle(Vec3(rng.Normal(), rng.Normal(), rng.Normal()).normalized(), 0.1) * truth.rotation,
        truth.translation * 1.1);
    const PoseRefinement a = RefinePoseLevenbergMarquardt(x, CornerPoints(s.kps_px), k, start);
    ASSERT_TRUE(a.valid);
    EXPECT_TRUE(a.improved);
    EXPECT_TRUE(testing::PosesNear(a.cam_from_object, truth, 1e-9, 1e-9 * truth.translation.norm()));
    EXPECT_LT(a.final_rms_px, 1e-8);
    EXPECT_LE(a.final_rms_px, a.initial_rms_px);

    std::vector<Vec2> noisy = CornerPoints(s.kps_px);
    for (Vec2& p : noisy) p += Vec2(rng.Normal(), rng.Normal());
    const PoseResult cv_opt = SolvePnp(noisy, ListVertexIndices(8), rel, k);
    ASSERT_TRUE(cv_opt.ok());
    const PoseRefinement b = RefinePoseLevenbergMarquardt(x, noisy, k, cv_opt.cam_from_object);
    ASSERT_TRUE(b.valid);
    EXPECT_LE(b.final_rms_px, b.initial_rms_px);
    EXPECT_NEAR(b.final_rms_px, cv_opt.rms_reprojection_error_px, 1e-6);
    EXPECT_TRUE(
        testing::PosesNear(b.cam_from_object, cv_opt.cam_from_object, 1e-7, 1e-7 * truth.translation.norm()));
  }
  // Invalid starts: a point behind the camera, no points.
  const std::vector<Vec3> x = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  const std::vector<Vec2> p(4, Vec2(300, 400));
  EXPECT_FALSE(
      RefinePoseLevenbergMarquardt(x, p, k, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0, 0, -0.5))).valid);
  EXPECT_FALSE(RefinePoseLevenbergMarquardt({}, {}, k, Rigid3()).valid);
}

TEST(Pnp, CoplanarSubsetsUseIterativeBecauseEpnpFailsThere) {
  // 4 corners of one face, or of a diagonal plane: ITERATIVE's homography branch
  // is exact; the reference's literal rule (EPnP below 6 points) is not (shown here).
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<std::vector<int>> planar = {{0, 1, 2, 3}, {2, 3, 6, 7}, {0, 1, 6, 7}, {1, 3, 5, 7}};
  PnpOptions literal;
  literal.planar_uses_iterative = false;
  literal.few_points = FewPointsSolver::kReferenceEpnp;
  std::vector<double> literal_rms;
  for (int i = 0; i < 40; ++i) {
    Rng rng(SeedFor(6, "test_pnp_planar", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    const std::vector<int>& subset = planar[i % planar.size()];
    std::vector<Vec2> pts;
    for (int j : subset) pts.push_back(s.kps_px[j + 1]);
    const PoseResult r = SolvePnp(pts, subset, rel, k);
    ASSERT_TRUE(r.ok()) << r.ToString();
    EXPECT_EQ(r.method, PoseMethod::kIterative);
    EXPECT_TRUE(testing::PosesNear(r.cam_from_object, s.box.target_from_box, 1e-6,
                                   1e-6 * s.box.target_from_box.translation.norm()));
    const PoseResult e = SolvePnp(pts, subset, rel, k, literal);
    EXPECT_EQ(e.method, PoseMethod::kEpnp);
    EXPECT_TRUE(AllFinite(e));
    literal_rms.push_back(e.ok() ? e.rms_reprojection_error_px : 1e9);
  }
  std::nth_element(literal_rms.begin(), literal_rms.begin() + 20, literal_rms.end());
  EXPECT_GT(literal_rms[20], 1.0) << "EPnP on coplanar points was expected to fail (median RMS px)";
  std::printf("EPnP on 4 coplanar exact points: median RMS %.3g px (ITERATIVE: exact)\n", literal_rms[20]);
}

TEST(Pnp, FewerThanFourPointsFail) {
  Rng rng(SeedFor(7, "test_pnp_few"));
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1, 1, 1);
  const SyntheticBox s = RandomBox(rng, k, rel, 1.0);
  const std::vector<Vec2> all = CornerPoints(s.kps_px);
  const PoseResult r3 = SolvePnp({all[0], all[1], all[2]}, {0, 1, 2}, rel, k);
  EXPECT_EQ(r3.status, PoseStatus::kTooFewPoints);
  EXPECT_EQ(r3.num_points, 3);
  EXPECT_TRUE(AllFinite(r3));
  const PoseResult r0 = SolvePnp({}, {}, rel, k);
  EXPECT_EQ(r0.status, PoseStatus::kTooFewPoints);
  // Six points but only three distinct vertices: still too few.
  const PoseResult dup =
      SolvePnp({all[0], all[0], all[1], all[1], all[2], all[2]}, {0, 0, 1, 1, 2, 2}, rel, k);
  EXPECT_EQ(dup.status, PoseStatus::kTooFewPoints) << dup.message;
  // Sentinels are dropped before counting: 8 points, 5 invalid -> 3 left.
  std::vector<Vec2> pts = all;
  for (int j = 3; j < 8; ++j) pts[j] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
  const PoseResult rs = SolvePnp(pts, ListVertexIndices(8), rel, k);
  EXPECT_EQ(rs.status, PoseStatus::kTooFewPoints);
  EXPECT_EQ(rs.num_points, 3);
  // ... 2 invalid -> 6 left, solved exactly.
  pts = all;
  pts[2] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
  pts[6] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
  const PoseResult r6 = SolvePnp(pts, ListVertexIndices(8), rel, k);
  ASSERT_TRUE(r6.ok()) << r6.ToString();
  EXPECT_EQ(r6.num_points, 6);
  EXPECT_TRUE(testing::PosesNear(r6.cam_from_object, s.box.target_from_box, 1e-6,
                                 1e-6 * s.box.target_from_box.translation.norm()));
}

TEST(Pnp, PoseBehindTheCameraIsRejected) {
  // Points of a box BEHIND the camera, projected with x/z (a point-reflected
  // scene projects identically): the exact fit has t_z < 0 and must be rejected.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  int behind = 0;
  for (int i = 0; i < 20; ++i) {
    Rng rng(SeedFor(8, "test_pnp_behind", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    SyntheticBox s = RandomBox(rng, k, rel, 1.0);
    s.box.target_from_box.translation = -s.box.target_from_box.translation;  // centre now at z < 0
    const Keypoints3 kps = s.box.Keypoints();
    std::vector<Vec2> pts;
    for (int j = 0; j < kNumVertices; ++j) pts.push_back(k.Project(kps[j + 1]));
    const PoseResult r = SolvePnp(pts, ListVertexIndices(8), rel, k);
    EXPECT_NE(r.status, PoseStatus::kOk) << r.ToString();
    EXPECT_TRUE(AllFinite(r));
    if (r.status == PoseStatus::kBehindCamera) ++behind;
  }
  EXPECT_EQ(behind, 20);
}

TEST(Pnp, CornerBehindTheCameraIsRejectedUnlessAllowed) {
  // A wide box whose centre is in front (z = 0.6) but whose corners reach z < 0.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1.0, 1.0, 2.0);
  const Box3 box{Rigid3(AxisAngle(Vec3(0, 1, 0), 0.4), Vec3(0.05, 0.02, 0.6)), rel};
  const Keypoints3 kps = box.Keypoints();
  bool some_behind = false;
  std::vector<Vec2> pts;
  for (int j = 0; j < kNumVertices; ++j) {
    some_behind = some_behind || kps[j + 1].z() < 0.0;
    pts.push_back(k.Project(kps[j + 1]));
  }
  ASSERT_TRUE(some_behind);
  const PoseResult r = SolvePnp(pts, ListVertexIndices(8), rel, k);
  EXPECT_EQ(r.status, PoseStatus::kBehindCamera) << r.ToString();
  EXPECT_NE(r.message.find("corner"), std::string::npos) << r.message;
  PnpOptions allow;
  allow.require_corners_in_front = false;
  const PoseResult a = SolvePnp(pts, ListVertexIndices(8), rel, k, allow);
  ASSERT_TRUE(a.ok()) << a.ToString();
  EXPECT_TRUE(testing::PosesNear(a.cam_from_object, box.target_from_box, 1e-6, 1e-6));
}

TEST(Pnp, DegenerateInputsGiveDefinedFailures) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1, 1, 1);
  const std::vector<int> v8 = ListVertexIndices(8);
  struct Case {
    std::string name;
    std::vector<Vec2> pts;
    std::string message_part;
  };
  std::vector<Case> cases;
  {
    std::vector<Vec2> line;
    for (int j = 0; j < 8; ++j) line.push_back(Vec2(100 + 20 * j, 200 + 10 * j));
    cases.push_back({"collinear", line, "collinear"});
  }
  cases.push_back({"identical", std::vector<Vec2>(8, Vec2(300, 400)), "coincide"});
  {
    std::vector<Vec2> pts(8, Vec2(300, 400));
    for (int j = 0; j < 8; ++j) pts[j] += Vec2(1e-5 * (j % 2), 1e-5 * (j / 2));
    cases.push_back({"nearly identical", pts, "coincide"});
  }
  {
    std::vector<Vec2> pts;
    for (int j = 0; j < 8; ++j) pts.push_back(Vec2(250 + 10 * (j & 4), 350 + 10 * (j & 2) + 3 * (j & 1)));
    pts[3].x() = kNaN;
    cases.push_back({"nan", pts, "not finite"});
    pts[3].x() = kInf;
    cases.push_back({"inf", pts, "not finite"});
    pts[3].x() = 1e9;
    cases.push_back({"huge", pts, "beyond"});
    pts[3].x() = -1e300;
    cases.push_back({"huge negative", pts, "beyond"});
  }
  for (const Case& c : cases) {
    PoseResult r;
    EXPECT_NO_THROW(r = SolvePnp(c.pts, v8, rel, k)) << c.name;
    EXPECT_EQ(r.status, PoseStatus::kSolverFailed) << c.name << ": " << r.ToString();
    EXPECT_NE(r.message.find(c.message_part), std::string::npos) << c.name << ": " << r.message;
    EXPECT_TRUE(AllFinite(r)) << c.name;
    EXPECT_TRUE(testing::PosesNear(r.cam_from_object, Rigid3(), 0.0, 0.0)) << c.name;
  }
  // Bad relative dims from a network head: failure, not a throw.
  for (const Vec3& bad :
       {Vec3(0, 1, 1), Vec3(-0.5, 1, 1), Vec3(1, 0, 1), Vec3(1, kNaN, 1), Vec3(kInf, 1, 1)}) {
    const PoseResult r = SolvePnp(cases[0].pts, v8, bad, k);
    EXPECT_EQ(r.status, PoseStatus::kSolverFailed) << bad.transpose();
    EXPECT_TRUE(AllFinite(r));
  }
}

TEST(Pnp, RandomGarbageNeverThrowsNorGivesNaN) {
  // Seeded fuzz: 600 point sets drawn from several bad distributions (far outside
  // the image, tiny clusters, large coordinates, duplicates). Every result is
  // finite and every ok result reprojects consistently with its own pose.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  int ok = 0;
  for (int i = 0; i < 600; ++i) {
    Rng rng(SeedFor(9, "test_pnp_garbage", {static_cast<std::uint64_t>(i)}));
    const int kind = i % 6;
    const int n = 4 + static_cast<int>(rng.UniformInt(13));
    std::vector<Vec2> pts;
    std::vector<int> v;
    for (int j = 0; j < n; ++j) {
      double sc = 1.0;
      Vec2 c(300, 400);
      if (kind == 1) sc = 1e-3;
      if (kind == 2) sc = 1e5;
      if (kind == 3) c = Vec2(-5e5, 5e5);
      Vec2 p = c + sc * Vec2(rng.Uniform(-300, 300), rng.Uniform(-300, 300));
      if (kind == 4 && j > 0) p = pts[0];
      pts.push_back(p);
      v.push_back(kind == 5 ? static_cast<int>(rng.UniformInt(2)) : j % 8);
    }
    const Vec3 rel(std::exp(rng.Uniform(-3, 3)), 1.0, std::exp(rng.Uniform(-3, 3)));
    PoseResult r;
    ASSERT_NO_THROW(r = SolvePnp(pts, v, rel, k)) << i;
    ASSERT_TRUE(AllFinite(r)) << i;
    if (r.ok()) {
      ++ok;
      for (int kp = 1; kp < kNumKeypoints; ++kp) EXPECT_GT(r.keypoints_cam[kp].z(), 0.0);
    } else {
      EXPECT_FALSE(r.message.empty());
    }
  }
  std::printf("garbage inputs: %d of 600 solved, the rest failed with a status\n", ok);
}

TEST(Pnp, IdentityRotationIsExactAndFinite) {
  // A zero rotation vector (docs/reference.md, Defects item 6: NVIDIA's port divides by its norm).
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(0.82, 1.0, 0.82);
  const Box3 box{Rigid3(Eigen::Quaterniond::Identity(), Vec3(0.1, -0.05, 4.0)), rel};
  const Keypoints2 px = ProjectKeypoints(k, box.Keypoints());
  const PoseResult r = SolvePnp(CornerPoints(px), ListVertexIndices(8), rel, k);
  ASSERT_TRUE(r.ok()) << r.ToString();
  EXPECT_TRUE(testing::PosesNear(r.cam_from_object, box.target_from_box, 1e-9, 1e-9));
}

TEST(Pnp, RotationVectorConversionMatchesOpenCvAndAxisAngle) {
  EXPECT_TRUE(testing::VecNear(RotationFromRotationVector(Vec3::Zero()).reshaped(),
                               Mat3::Identity().reshaped(), 0.0));
  for (int i = 0; i < 200; ++i) {
    Rng rng(SeedFor(10, "test_rvec", {static_cast<std::uint64_t>(i)}));
    const Vec3 axis = Vec3(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    // Angles from 1e-12 to pi (near-zero and near-pi included).
    const double angle = i < 20 ? std::pow(10.0, -12 + i * 0.5)
                                : (i < 30 ? M_PI - std::pow(10.0, -(i - 20)) : rng.Uniform(0, M_PI));
    const Vec3 r = axis * angle;
    cv::Mat cv_r;
    cv::Rodrigues(cv::Vec3d(r.x(), r.y(), r.z()), cv_r);
    Mat3 expected;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) expected(a, b) = cv_r.at<double>(a, b);
    const Mat3 got = RotationFromRotationVector(r);
    EXPECT_TRUE(testing::VecNear(got.reshaped(), expected.reshaped(), 1e-12)) << angle;
    EXPECT_TRUE(testing::VecNear(got.reshaped(), AxisAngle(axis, angle).toRotationMatrix().reshaped(), 1e-12))
        << angle;
  }
}

TEST(Pnp, ReprojectionErrorMatchesLeastSquaresTheoryUnderNoise) {
  // Seeded statistical test: with i.i.d. Gaussian pixel noise sigma on N points
  // and 6 pose parameters, the least-squares optimum has E[sum of squared
  // residuals] = sigma^2 (2N - 6) (to first order), i.e. E[rms^2] = sigma^2 (2N-6)/N.
  // A solver stopping short of the optimum would exceed it. 1000 trials, N = 16
  // (independent noise on both copies of each vertex): rms^2 is sigma^2 chi^2_26 / 16,
  // whose mean over 1000 trials has a standard error of 0.9%; tolerance 4%.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const double sigma = 0.5;
  const int n = 16;
  double sum = 0.0;
  int trials = 0;
  for (int i = 0; i < 1000; ++i) {
    Rng rng(SeedFor(11, "test_pnp_noise", {static_cast<std::uint64_t>(i)}));
    const Vec3 rel = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, rel, 1.0, 1.5, 3.0);
    std::vector<Vec2> pts = InterleavedPoints(s.kps_px);
    for (Vec2& p : pts) p += sigma * Vec2(rng.Normal(), rng.Normal());
    const PoseResult r = SolvePnp(pts, ListVertexIndices(16), rel, k);
    ASSERT_TRUE(r.ok()) << r.ToString();
    sum += r.rms_reprojection_error_px * r.rms_reprojection_error_px;
    ++trials;
  }
  const double expected = sigma * sigma * (2.0 * n - 6.0) / n;
  const double mean = sum / trials;
  EXPECT_NEAR(mean / expected, 1.0, 0.04) << "mean rms^2 " << mean << " expected " << expected;
  std::printf("noise sigma %.2f px: mean rms^2 %.4f, theory %.4f (ratio %.4f)\n", sigma, mean, expected,
              mean / expected);
}

TEST(Pnp, ListVertexIndicesFollowTheReferenceRule) {
  EXPECT_EQ(ListVertexIndices(8), (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(ListVertexIndices(16), (std::vector<int>{0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7}));
  const std::vector<int> s160 = ListVertexIndices(160);  // Sampling strategy: 20 per vertex
  EXPECT_EQ(s160[19], 0);
  EXPECT_EQ(s160[20], 1);
  EXPECT_EQ(s160[159], 7);
  EXPECT_THROW(ListVertexIndices(12), InputError);
  EXPECT_THROW(ListVertexIndices(0), InputError);
  std::array<bool, kNumVertices> valid;
  valid.fill(true);
  EXPECT_EQ(InterleavedVertexIndices(valid), ListVertexIndices(16));
  valid[1] = false;
  valid[6] = false;
  EXPECT_EQ(InterleavedVertexIndices(valid), (std::vector<int>{0, 0, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 7, 7}));
}

TEST(Pnp, CallerErrorsThrowInputError) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<Vec2> pts(8, Vec2(1, 2));
  EXPECT_THROW(SolvePnp(pts, {0, 1, 2}, Vec3::Ones(), k), InputError);
  EXPECT_THROW(SolvePnp(pts, {0, 1, 2, 3, 4, 5, 6, 8}, Vec3::Ones(), k), InputError);
  EXPECT_THROW(SolvePnp(pts, {0, 1, 2, 3, 4, 5, 6, -1}, Vec3::Ones(), k), InputError);
  Intrinsics bad = k;
  bad.fx = 0;
  EXPECT_THROW(SolvePnp(pts, ListVertexIndices(8), Vec3::Ones(), bad), InputError);
  PnpOptions post;
  post.reference_post_checks = true;
  EXPECT_THROW(SolvePnp(pts, ListVertexIndices(8), Vec3::Ones(), k, post), InputError);
  PnpOptions opt;
  opt.points.max_abs_coordinate_px = 0;
  try {
    SolvePnp(pts, ListVertexIndices(8), Vec3::Ones(), k, opt);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("points.max_abs_coordinate_px"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
  }
  opt = PnpOptions();
  opt.points.collinearity_tolerance = 1.0;
  EXPECT_THROW(SolvePnp(pts, ListVertexIndices(8), Vec3::Ones(), k, opt), InputError);
}

TEST(Pnp, DeterministicAcrossThreads) {
  // Same inputs, same bytes, whatever the thread count.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const int n = 64;
  std::vector<std::vector<Vec2>> inputs(n);
  std::vector<Vec3> dims(n);
  for (int i = 0; i < n; ++i) {
    Rng rng(SeedFor(12, "test_pnp_threads", {static_cast<std::uint64_t>(i)}));
    dims[i] = RandomRelativeDims(rng);
    const SyntheticBox s = RandomBox(rng, k, dims[i], 1.0);
    inputs[i] = InterleavedPoints(s.kps_px);
    for (Vec2& p : inputs[i]) p += Vec2(rng.Normal(), rng.Normal());
  }
  auto run = [&](int threads) {
    std::vector<PoseResult> out(n);
    ParallelFor(n, threads,
                [&](long long i) { out[i] = SolvePnp(inputs[i], ListVertexIndices(16), dims[i], k); });
    return out;
  };
  const std::vector<PoseResult> a = run(1);
  const std::vector<PoseResult> b = run(4);
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(a[i].cam_from_object.rotation.coeffs(), b[i].cam_from_object.rotation.coeffs());
    EXPECT_EQ(a[i].cam_from_object.translation, b[i].cam_from_object.translation);
    EXPECT_EQ(a[i].rms_reprojection_error_px, b[i].rms_reprojection_error_px);
  }
}

// ---- Reference post-checks (docs/reference.md#post-checks), hand-made cases ----

std::array<Vec2, kNumVertices> CornersWithOutside(int outside, int w, int h) {
  std::array<Vec2, kNumVertices> c;
  for (int j = 0; j < kNumVertices; ++j) c[j] = j < outside ? Vec2(-5.0, 0.5 * h) : Vec2(0.5 * w, 0.5 * h);
  return c;
}

TEST(PostCheck, CountThresholdsPerCategory) {
  const int w = 600;
  const int h = 800;
  const Vec2 centre(300, 400);
  EXPECT_EQ(ReferencePostCheckThreshold("book"), 6);
  EXPECT_EQ(ReferencePostCheckThreshold("chair"), 6);
  EXPECT_EQ(ReferencePostCheckThreshold("cereal_box"), 6);
  EXPECT_EQ(ReferencePostCheckThreshold("camera"), 3);
  EXPECT_EQ(ReferencePostCheckThreshold("bottle"), 3);
  EXPECT_EQ(ReferencePostCheckThreshold("cup"), 3);
  for (const char* c : {"bike", "laptop", "shoe"}) EXPECT_EQ(ReferencePostCheckThreshold(c), 0) << c;
  // book: 5 outside passes, 6 rejects.
  EXPECT_TRUE(ReferencePostCheck(centre, CornersWithOutside(5, w, h), w, h, "book").ok());
  const PostCheckResult b6 = ReferencePostCheck(centre, CornersWithOutside(6, w, h), w, h, "book");
  EXPECT_FALSE(b6.ok());
  EXPECT_EQ(b6.status, PostCheckStatus::kTooManyOutside);
  EXPECT_EQ(b6.num_outside, 6);
  EXPECT_EQ(b6.ToString().rfind("too_many_outside: post-check: 6 of 9", 0), 0u) << b6.ToString();
  // cup: 2 passes, 3 rejects.
  EXPECT_TRUE(ReferencePostCheck(centre, CornersWithOutside(2, w, h), w, h, "cup").ok());
  EXPECT_FALSE(ReferencePostCheck(centre, CornersWithOutside(3, w, h), w, h, "cup").ok());
  EXPECT_FALSE(ReferencePostCheck(centre, CornersWithOutside(3, w, h), w, h, "camera").ok());
  // bike / laptop / shoe: all 8 corners outside still pass while the centre is inside.
  for (const char* c : {"bike", "laptop", "shoe"}) {
    EXPECT_TRUE(ReferencePostCheck(centre, CornersWithOutside(8, w, h), w, h, c).ok()) << c;
  }
}

TEST(PostCheck, CentreCountsAsOneOfNineAndMustBeStrictlyInside) {
  const int w = 600;
  const int h = 800;
  // The centre outside counts towards the 9: 5 corners + centre = 6 for a chair.
  const PostCheckResult r = ReferencePostCheck(Vec2(-1, 400), CornersWithOutside(5, w, h), w, h, "chair");
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.num_outside, 6);
  EXPECT_NE(r.message.find("6 of 9"), std::string::npos) << r.message;
  // Centre outside rejects every category, even with all corners inside.
  for (const char* c : {"bike", "book", "bottle", "camera", "cereal_box", "chair", "cup", "laptop", "shoe"}) {
    EXPECT_FALSE(ReferencePostCheck(Vec2(300, 801), CornersWithOutside(0, w, h), w, h, c).ok()) << c;
  }
  // Borders: a corner exactly on x = 0 or x = W counts as inside [0, 1]; the
  // centre exactly on the border is not strictly inside (0, 1).
  std::array<Vec2, kNumVertices> border = CornersWithOutside(0, w, h);
  for (int j = 0; j < 4; ++j) border[j] = Vec2(j % 2 == 0 ? 0.0 : w, j < 2 ? 0.0 : h);
  const PostCheckResult rb = ReferencePostCheck(Vec2(300, 400), border, w, h, "cup");
  EXPECT_TRUE(rb.ok());
  EXPECT_EQ(rb.ToString(), "ok: ok");
  EXPECT_EQ(rb.num_outside, 0);
  const PostCheckResult rc = ReferencePostCheck(Vec2(0.0, 400), border, w, h, "bike");
  EXPECT_FALSE(rc.ok());
  EXPECT_EQ(rc.status, PostCheckStatus::kCentreOutside);
  EXPECT_FALSE(rc.center_inside);
  EXPECT_EQ(rc.num_outside, 0);
}

TEST(PostCheck, AppliedBySolvePnpOnlyWhenEnabled) {
  // A box near the right image border: 4 corners and the reference centre inside, 4 corners outside.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1, 1, 1);
  const Box3 box{Rigid3(AxisAngle(Vec3(0, 1, 0), 0.0), Vec3(1.2, 0.0, 3.0)), rel};
  const Keypoints2 px = ProjectKeypoints(k, box.Keypoints());
  const PoseResult plain = SolvePnp(CornerPoints(px), ListVertexIndices(8), rel, k);
  ASSERT_TRUE(plain.ok()) << plain.ToString();
  const PostCheckResult direct = ReferencePostCheck(plain, k, "cup");
  ASSERT_EQ(direct.num_outside, 4) << "test setup";
  ASSERT_TRUE(direct.center_inside) << "test setup";
  PnpOptions post;
  post.reference_post_checks = true;
  const PoseResult cup = SolvePnp(CornerPoints(px), ListVertexIndices(8), rel, k, post, "cup");
  EXPECT_EQ(cup.status, PoseStatus::kPostCheck) << cup.ToString();
  EXPECT_TRUE(AllFinite(cup));
  const PoseResult book = SolvePnp(CornerPoints(px), ListVertexIndices(8), rel, k, post, "book");
  EXPECT_TRUE(book.ok()) << book.ToString();
  // The reference centre is the mean of the 8 reprojections, not the projected 3D centre.
  Vec2 mean = Vec2::Zero();
  for (int j = 1; j < kNumKeypoints; ++j) mean += px[j];
  EXPECT_TRUE(testing::VecNear(plain.reference_center_px, mean / 8.0, 1e-6));
  EXPECT_GT((plain.reference_center_px - plain.keypoints_px[0]).norm(), 0.1);
}

}  // namespace
}  // namespace cpsim
