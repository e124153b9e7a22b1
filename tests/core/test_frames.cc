#include <gtest/gtest.h>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/frames.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

TEST(Frames, AxisSwapIsAProperInvolution) {
  const Mat3 m = CenterPoseAxisSwap();
  EXPECT_NEAR(m.determinant(), 1.0, 1e-15);
  EXPECT_TRUE(testing::VecNear((m * m).reshaped(), Mat3::Identity().reshaped(), 0.0));
}

TEST(Frames, PointConversionMatchesCenterPoseRule) {
  // docs/reference.md#camera-frames: t_gl = (t_y, t_x, -t_z).
  EXPECT_TRUE(testing::VecNear(GlFromCvPoint(Vec3(1, 2, 3)), Vec3(2, 1, -3), 0.0));
  const Vec3 p(0.3, -0.7, 2.5);
  EXPECT_TRUE(testing::VecNear(CvFromGlPoint(GlFromCvPoint(p)), p, 0.0));
  // Visible points (z_cv > 0) have z_gl < 0.
  EXPECT_LT(GlFromCvPoint(p).z(), 0.0);
}

TEST(Frames, PoseConversionIsConsistentWithPoints) {
  const Rigid3 cam_from_object(AxisAngle(Vec3(0.2, 1, -0.4), 0.9), Vec3(0.1, 0.2, 1.5));
  const Rigid3 gl = GlFromCvPose(cam_from_object);
  for (const Vec3& x : UnitCuboidKeypoints()) {
    EXPECT_TRUE(testing::VecNear(gl * x, GlFromCvPoint(cam_from_object * x), 1e-12));
  }
  EXPECT_TRUE(testing::PosesNear(CvFromGlPose(gl), cam_from_object, 1e-12, 1e-12));
  // R_gl = M R_cv.
  EXPECT_TRUE(testing::VecNear(gl.RotationMatrix().reshaped(),
                               (CenterPoseAxisSwap() * cam_from_object.RotationMatrix()).reshaped(), 1e-12));
}

TEST(Frames, CenterPoseProjectionReproducesPixels) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Mat4 p = CenterPoseProjectionMatrix(k);
  const Vec3 points[] = {{0, 0, 1}, {0.2, -0.3, 1.1}, {-0.5, 0.4, 3.0}, {0.01, 0.02, 0.5}};
  for (const Vec3& x : points) {
    const Vec2 expected = k.Project(x);
    const Vec2 got = CenterPoseProject(p, GlFromCvPoint(x), k.width, k.height);
    EXPECT_TRUE(testing::VecNear(got, expected, 1e-9));
  }
  const Intrinsics back = IntrinsicsFromCenterPoseProjection(p, k.width, k.height);
  EXPECT_NEAR(back.fx, k.fx, 1e-9);
  EXPECT_NEAR(back.fy, k.fy, 1e-9);
  EXPECT_NEAR(back.cx, k.cx, 1e-9);
  EXPECT_NEAR(back.cy, k.cy, 1e-9);
}

TEST(Frames, CenterPoseProjectionSwapsRowsAndColumns) {
  // Image column u follows ndc_y and row v follows ndc_x (docs/reference.md#camera-frames): a point
  // to the camera's right (x_cv > 0) moves u, not v.
  const Intrinsics k{500, 600, 300, 400, 600, 800};
  const Mat4 p = CenterPoseProjectionMatrix(k);
  const Vec2 a = CenterPoseProject(p, GlFromCvPoint(Vec3(0, 0, 2)), k.width, k.height);
  const Vec2 b = CenterPoseProject(p, GlFromCvPoint(Vec3(0.2, 0, 2)), k.width, k.height);
  EXPECT_NEAR(b.x() - a.x(), 500 * 0.1, 1e-9);
  EXPECT_NEAR(b.y() - a.y(), 0.0, 1e-9);
}

}  // namespace
}  // namespace cpsim
