// Error metrics (pipeline/eval/metrics.h) on known geometry, and the symmetry rule.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/metrics.h"
#include "tests/eval/eval_test_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::MakeGt;
using testing::TestIntrinsics;
using testing::UprightPose;

constexpr double kDeg = M_PI / 180.0;

TEST(Error2d, UniformShiftOfTheCornersAndCentreIgnored) {
  const Intrinsics intr = TestIntrinsics();
  const ObjectAnnotation g = MakeGt("book", 1, UprightPose(0.05, 0.02, 1.5), Vec3(0.2, 0.05, 0.3));
  const Keypoints2 gt = NormalizeKeypoints(g.keypoints_2d, intr.width, intr.height);
  Keypoints2 pred = gt;
  for (int i = 1; i < 9; ++i) pred[i] += Vec2(0.03, -0.04);
  pred[0] += Vec2(0.5, 0.5);  // the centre does not count
  EXPECT_NEAR(Error2d(pred, gt), 0.05, 1e-15);
  EXPECT_NEAR(CornerDistance(pred, gt), std::sqrt(8.0) * 0.05, 1e-15);
  EXPECT_EQ(Error2d(gt, gt), 0.0);
  // Normalisation divides x by W and y by H.
  const Keypoints2 n = NormalizeKeypoints(g.keypoints_2d, 600, 800);
  EXPECT_DOUBLE_EQ(n[3].x(), g.keypoints_2d[3].x() / 600.0);
  EXPECT_DOUBLE_EQ(n[3].y(), g.keypoints_2d[3].y() / 800.0);
}

// cam_from_box with the camera at `c` in the box frame, camera rotated arbitrarily.
Rigid3 CameraAt(const Vec3& c, const Eigen::Quaterniond& cam_from_box_rotation) {
  return Rigid3(cam_from_box_rotation, -(cam_from_box_rotation * c));
}

TEST(Viewpoint, AnglesOfKnownCameraPositions) {
  const Eigen::Quaterniond rots[] = {Eigen::Quaterniond::Identity(), AxisAngle(Vec3(1, 2, 3), 0.9),
                                     AxisAngle(Vec3(-1, 0.5, 0.2), 2.5)};
  struct Case {
    Vec3 c;
    double az, el;
  };
  const Case cases[] = {
      {{1, 1, 0}, 0.0, 45.0},                // along +x, raised 45 degrees
      {{0, 0, 2}, 90.0, 0.0},                // in front (+z)
      {{-1, 0, 0}, 180.0, 0.0},              // behind along -x
      {{0, -3, -3}, -90.0, -45.0},           // below and at the back
      {{std::sqrt(3.0), 2, 1}, 30.0, 45.0},  // az = atan2(1, sqrt 3) = 30; hypot = 2 -> el 45
  };
  for (const auto& r : rots) {
    for (const auto& k : cases) {
      const Viewpoint v = ComputeViewpoint(CameraAt(k.c, r));
      EXPECT_NEAR(AzimuthErrorDeg(v.azimuth_deg, k.az), 0.0, 1e-12) << k.c.transpose();  // -180 = 180
      EXPECT_NEAR(v.elevation_deg, k.el, 1e-12) << k.c.transpose();
      EXPECT_TRUE(testing::VecNear(CameraPositionInBox(CameraAt(k.c, r)), k.c, 1e-12));
    }
  }
  // Camera at the box centre: atan2(0, 0) = 0, defined.
  const Viewpoint centre = ComputeViewpoint(Rigid3());
  EXPECT_EQ(centre.azimuth_deg, 0.0);
  EXPECT_EQ(centre.elevation_deg, 0.0);
}

TEST(Viewpoint, AzimuthErrorWrapsAt180) {
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(179.0, -179.0), 2.0);
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(-170.0, 170.0), 20.0);
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(10.0, -10.0), 20.0);
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(180.0, -180.0), 0.0);
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(90.0, -90.0), 180.0);  // exactly 180 is not wrapped
  EXPECT_DOUBLE_EQ(AzimuthErrorDeg(-90.0, 91.0), 179.0);  // 181 wraps to 179
  // Through real boxes: camera just either side of the -x axis.
  const Rigid3 a = CameraAt(Vec3(-1, 0, 0.01), Eigen::Quaterniond::Identity());
  const Rigid3 b = CameraAt(Vec3(-1, 0, -0.01), Eigen::Quaterniond::Identity());
  EXPECT_NEAR(ComputeViewpointError(a, b).azimuth_deg, 2 * std::atan(0.01) / kDeg, 1e-9);
}

TEST(Viewpoint, TurningTheBoxAboutItsUpAxisChangesOnlyAzimuth) {
  // Rotating the box by phi about its own y axis moves the camera, in the box
  // frame, by -phi about y: azimuth error = phi, elevation error = 0.
  const Rigid3 gt = UprightPose(0.1, -0.05, 2.0, 0.4, 0.5);
  for (double phi_deg : {5.0, 20.0, 37.0, 90.0, 170.0, 200.0}) {
    const Rigid3 pred(gt.rotation * AxisAngle(Vec3::UnitY(), phi_deg * kDeg), gt.translation);
    const ViewpointError e = ComputeViewpointError(pred, gt);
    const double expected = phi_deg > 180 ? 360 - phi_deg : phi_deg;
    EXPECT_NEAR(e.azimuth_deg, expected, 1e-9) << phi_deg;
    EXPECT_NEAR(e.elevation_deg, 0.0, 1e-9) << phi_deg;
  }
  // Tilting the camera view (box pitched about its x axis through the camera
  // line) changes the elevation.
  const Rigid3 g0(Eigen::Quaterniond::Identity(),
                  Vec3(0, 0, 2));  // camera at (0, 0, -2) in the box: az -90, el 0
  const Rigid3 tilted(AxisAngle(Vec3::UnitX(), 10 * kDeg), Vec3(0, 0, 2));
  EXPECT_NEAR(ComputeViewpointError(tilted, g0).elevation_deg, 10.0, 1e-9);
}

TEST(DimsAndDistanceErrors, KnownValues) {
  EXPECT_NEAR(RelativeDimsError(Vec3(2, 1, 1), Vec3(1, 1, 1)), 1.0, 1e-15);
  EXPECT_NEAR(RelativeDimsError(Vec3(0.4, 0.2, 0.6), Vec3(2, 1, 3)), 0.0, 1e-15);  // same relative dims
  // r_pred = (0.5, 1, 1), r_gt = (1, 1, 2): 0.5/1 + 0 + 1/2 = 1.
  EXPECT_NEAR(RelativeDimsError(Vec3(1, 2, 2), Vec3(1, 1, 2)), 1.0, 1e-15);
  EXPECT_NEAR(MetricScaleError(Vec3(1, 1.1, 1), Vec3(3, 1.0, 3)), 0.1, 1e-15);
  EXPECT_NEAR(MetricScaleError(Vec3(1, 0.5, 1), Vec3(1, 1.0, 1)), 0.5, 1e-15);

  const Keypoints3 gt = TransformKeypoints(UprightPose(0, 0, 2, 0.3), CuboidKeypoints(Vec3(0.3, 0.5, 0.2)));
  Keypoints3 shifted = gt;
  for (auto& p : shifted) p += Vec3(0.03, 0.0, -0.04);
  EXPECT_NEAR(AddError(shifted, gt), 0.05, 1e-15);
  EXPECT_LE(AddSError(shifted, gt), AddError(shifted, gt));
  // Relabelled corners (the box turned by 180 degrees about y maps the corner set
  // onto itself): ADD > 0, ADD-S = 0.
  const Keypoints3 turned = RotateKeypointsAboutUp(gt, M_PI);
  EXPECT_GT(AddError(turned, gt), 0.1);
  EXPECT_NEAR(AddSError(turned, gt), 0.0, 1e-12);
}

TEST(RotateKeypointsAboutUp, FullTurnAndAxis) {
  const Keypoints3 k =
      TransformKeypoints(UprightPose(0.2, 0.1, 1.4, 0.7), CuboidKeypoints(Vec3(0.3, 0.5, 0.2)));
  const Keypoints3 full = RotateKeypointsAboutUp(k, 2 * M_PI);
  for (int i = 0; i < 9; ++i) EXPECT_TRUE(testing::VecNear(full[i], k[i], 1e-12));
  const Keypoints3 q = RotateKeypointsAboutUp(k, 0.6);
  EXPECT_TRUE(testing::VecNear(q[0], k[0], 1e-12));
  EXPECT_TRUE(testing::VecNear(Vec3(q[3] - q[1]), Vec3(k[3] - k[1]), 1e-12));
  // Degenerate axis: unchanged.
  Keypoints3 flat = k;
  flat[3] = flat[1];
  const Keypoints3 same = RotateKeypointsAboutUp(flat, 1.0);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(same[i], flat[i]);
}

TEST(SymmetricError2d, MinimumOverGtRotationsFindsTheTurn) {
  const Intrinsics intr = TestIntrinsics();
  // Square cross-section (x = z): a 90-degree turn (25 steps of 3.6 degrees) maps
  // the box onto itself, so the predicted corners of the turned box match a
  // rotated GT exactly.
  const ObjectAnnotation g = MakeGt("bottle", 1, UprightPose(0.0, 0.05, 1.2, 0.2), Vec3(0.08, 0.25, 0.08));
  const Keypoints2 gt_norm = NormalizeKeypoints(g.keypoints_2d, intr.width, intr.height);
  const Keypoints3 turned = RotateKeypointsAboutUp(g.keypoints_3d, M_PI / 2);
  const Keypoints2 pred = NormalizeKeypoints(ProjectKeypoints(intr, turned), intr.width, intr.height);
  EXPECT_GT(Error2d(pred, gt_norm), 0.01);
  const SymmetricError2d s = MinError2dOverGtRotations(pred, gt_norm, g.keypoints_3d, intr, 100);
  EXPECT_NEAR(s.error, 0.0, 1e-12);
  EXPECT_EQ(s.best_index, 25);
  // N = 1: no sweep.
  EXPECT_EQ(MinError2dOverGtRotations(pred, gt_norm, g.keypoints_3d, intr, 1).error, Error2d(pred, gt_norm));
}

TEST(SymmetryRule, CategoriesMugsAnnotationAndSwitches) {
  SymmetryOptions o;
  const Rigid3 pose = UprightPose(0, 0, 1);
  ObjectAnnotation bottle = MakeGt("bottle", 1, pose, Vec3(0.1, 0.3, 0.1));
  ObjectAnnotation cup = MakeGt("cup", 1, pose, Vec3(0.1, 0.1, 0.1));
  ObjectAnnotation mug = MakeGt("mug", 1, pose, Vec3(0.1, 0.1, 0.12));
  ObjectAnnotation cup_mug = cup;
  cup_mug.attributes["mug"] = true;
  ObjectAnnotation book = MakeGt("book", 1, pose, Vec3(0.2, 0.05, 0.3));
  ObjectAnnotation chair = MakeGt("chair", 1, pose, Vec3(0.5, 1.0, 0.5));
  chair.symmetry.type = Symmetry::Type::kDiscreteY;
  chair.symmetry.order = 4;
  ObjectAnnotation vase = MakeGt("vase", 1, pose, Vec3(0.1, 0.3, 0.1));
  vase.symmetry.type = Symmetry::Type::kContinuousY;
  EXPECT_EQ(SymmetryRotations(bottle, o), 100);
  EXPECT_EQ(SymmetryRotations(cup, o), 100);
  EXPECT_EQ(SymmetryRotations(mug, o), 100);
  EXPECT_EQ(SymmetryRotations(book, o), 1);  // non-symmetric categories are not rotated
  EXPECT_EQ(SymmetryRotations(chair, o), 4);
  EXPECT_EQ(SymmetryRotations(vase, o), 100);
  o.mugs = false;
  EXPECT_EQ(SymmetryRotations(mug, o), 1);
  o.categories = {"bottle"};
  EXPECT_EQ(SymmetryRotations(cup_mug, o), 1);
  o.mugs = true;
  EXPECT_EQ(SymmetryRotations(cup_mug, o), 100);
  o.use_annotation = false;
  EXPECT_EQ(SymmetryRotations(chair, o), 1);
  o.rotations = 36;
  EXPECT_EQ(SymmetryRotations(bottle, o), 36);
  o.enabled = false;
  EXPECT_EQ(SymmetryRotations(bottle, o), 1);
  o.rotations = 0;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(Thresholds, AreNumpyLinspace) {
  const ThresholdArray t = LinspaceThresholds(0.1);
  EXPECT_EQ(t[0], 0.0);
  EXPECT_EQ(t[20], 0.1);
  EXPECT_EQ(t[1], 0.1 / 20);  // numpy: i * (max / 20)
  EXPECT_EQ(t[7], 7 * (0.1 / 20));
  EXPECT_EQ(LinspaceThresholds(1.0)[kHeadlineBin], 0.5);
  EXPECT_EQ(LinspaceThresholds(30.0)[kHeadlineBin], 15.0);
  EXPECT_EQ(LinspaceThresholds(20.0)[kHeadlineBin], 10.0);
}

}  // namespace
}  // namespace cpsim
