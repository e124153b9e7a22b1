// PoseSolver stage: dims sources, post-checks for lifting, FillPrediction.
#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/core/prediction.h"
#include "pipeline/core/random.h"
#include "pipeline/pose/pose_solver.h"
#include "tests/pose/pose_test_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

TEST(PoseSolver, DimsSourcesSelectTheModel) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(50, "test_pose_solver"));
  const Vec3 rel(0.47, 1.0, 0.57);  // chair, docs/reference.md#relative-dims
  const testing::SyntheticBox s = testing::RandomBox(rng, k, rel, 0.9);
  PoseInput in;
  in.points_px = testing::InterleavedPoints(s.kps_px);
  in.vertex_indices = ListVertexIndices(16);
  in.predicted_relative_dims = Vec3(0.6, 1.0, 0.5);  // a wrong prediction
  in.gt_relative_dims = rel;
  PoseSolverOptions opt;
  const Rigid3 truth(s.box.target_from_box.rotation, s.box.target_from_box.translation / 0.9);

  opt.dims_source = DimsSource::kPredicted;
  const PoseResult pred = EstimatePose(in, k, opt);
  ASSERT_TRUE(pred.ok());
  EXPECT_TRUE(testing::VecNear(pred.dims, in.predicted_relative_dims, 1e-15));
  EXPECT_GT(pred.rms_reprojection_error_px, 0.1);  // the wrong model cannot fit exactly

  opt.dims_source = DimsSource::kGroundTruth;
  const PoseResult gt = EstimatePose(in, k, opt);
  ASSERT_TRUE(gt.ok());
  EXPECT_TRUE(testing::PosesNear(gt.cam_from_object, truth, 1e-6, 1e-6 * truth.translation.norm()));

  opt.dims_source = DimsSource::kLifting;
  const PoseResult lift = EstimatePose(in, k, opt);
  ASSERT_TRUE(lift.ok());
  EXPECT_EQ(lift.method, PoseMethod::kLifting);
  EXPECT_TRUE(testing::VecNear(lift.dims, rel, 1e-6));
  EXPECT_TRUE(testing::PosesNear(lift.cam_from_object, truth, 1e-6, 1e-6 * truth.translation.norm()));

  // gt without GT dims is a caller error.
  in.gt_relative_dims.reset();
  opt.dims_source = DimsSource::kGroundTruth;
  EXPECT_THROW(EstimatePose(in, k, opt), InputError);
}

TEST(PoseSolver, PostChecksApplyToLiftingToo) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 rel(1, 1, 1);
  // 4 corners outside the image on the right (see test_pnp PostCheck case).
  const Box3 box{Rigid3(Eigen::Quaterniond::Identity(), Vec3(1.2, 0.0, 3.0)), rel};
  const Keypoints2 px = ProjectKeypoints(k, box.Keypoints());
  PoseInput in;
  in.points_px = testing::CornerPoints(px);
  in.vertex_indices = ListVertexIndices(8);
  in.category = "bottle";
  PoseSolverOptions opt;
  opt.dims_source = DimsSource::kLifting;
  EXPECT_TRUE(EstimatePose(in, k, opt).ok());
  opt.pnp.reference_post_checks = true;
  EXPECT_EQ(EstimatePose(in, k, opt).status, PoseStatus::kPostCheck);
  in.category = "laptop";
  EXPECT_TRUE(EstimatePose(in, k, opt).ok());
  in.category.clear();
  EXPECT_THROW(EstimatePose(in, k, opt), InputError);
}

TEST(PoseSolver, DimsSourceNamesRoundTrip) {
  for (DimsSource s : {DimsSource::kPredicted, DimsSource::kGroundTruth, DimsSource::kLifting}) {
    EXPECT_EQ(ParseDimsSource(DimsSourceName(s)), s);
  }
  try {
    ParseDimsSource("oracle", "run.yaml", "pose.dims");
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("run.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find("pose.dims"), std::string::npos) << what;
    EXPECT_NE(what.find("predicted, gt, lifting"), std::string::npos) << what;
  }
}

TEST(PoseSolver, FillPredictionWritesPoseAndScale) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(51, "test_fill_prediction"));
  const testing::SyntheticBox s = testing::RandomBox(rng, k, Vec3(0.82, 1, 0.82), 0.12);
  const PoseResult pose =
      SolvePnp(testing::CornerPoints(s.kps_px), ListVertexIndices(8), Vec3(0.82, 1, 0.82), k);
  ASSERT_TRUE(pose.ok());
  const ScaleResult sr = ScaleFromHeight(pose, 0.12);
  const PoseResult metric = ApplyScale(pose, sr);
  PredictedObject obj;
  FillPrediction(metric, &sr, &obj);
  EXPECT_EQ(obj.pose_status, PoseStatus::kOk);
  EXPECT_EQ(obj.pnp_points, 8);
  EXPECT_TRUE(testing::PosesNear(obj.cam_from_object, s.box.target_from_box, 1e-6, 1e-6));
  EXPECT_TRUE(testing::VecNear(obj.dims, s.box.dims, 1e-9));
  EXPECT_TRUE(testing::VecNear(obj.kps_pnp[3], s.kps_px[3], 1e-6));
  EXPECT_TRUE(testing::VecNear(obj.kps_3d_cam[0], s.kps_cam[0], 1e-6));
  EXPECT_EQ(obj.scale_method, "height");
  EXPECT_TRUE(obj.scale_ok);
  EXPECT_EQ(obj.scale_status, "ok");
  EXPECT_NEAR(obj.scale_factor, 0.12, 1e-12);
  // Failure: defaults, scale not ok.
  PredictedObject failed;
  FillPrediction(PoseFailure(PoseStatus::kTooFewPoints, "3 valid points", PoseMethod::kNone, 3), nullptr,
                 &failed);
  EXPECT_EQ(failed.pose_status, PoseStatus::kTooFewPoints);
  EXPECT_EQ(failed.pnp_points, 3);
  EXPECT_EQ(failed.scale_method, "none");
  EXPECT_FALSE(failed.scale_ok);
  EXPECT_EQ(failed.scale_status, "not_run");
  EXPECT_EQ(failed.scale_factor, 1.0);
}

}  // namespace
}  // namespace cpsim
