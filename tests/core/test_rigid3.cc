#include <gtest/gtest.h>

#include <numbers>

#include "pipeline/core/rigid3.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

TEST(Rigid3, ComposeAndInverse) {
  const Rigid3 a_from_b(AxisAngle(Vec3(0, 0, 1), std::numbers::pi / 2), Vec3(1, 0, 0));
  const Rigid3 b_from_c(AxisAngle(Vec3(1, 0, 0), 0.3), Vec3(0, 2, 0));
  const Vec3 x_c(0.1, 0.2, 0.3);
  EXPECT_TRUE(testing::VecNear((a_from_b * b_from_c) * x_c, a_from_b * (b_from_c * x_c), 1e-12));
  EXPECT_TRUE(testing::VecNear(a_from_b.Inverse() * (a_from_b * x_c), x_c, 1e-12));
  // 90 degrees about z maps x to y: (1,0,0) -> (0,1,0), plus t.
  EXPECT_TRUE(testing::VecNear(a_from_b * Vec3(1, 0, 0), Vec3(1, 1, 0), 1e-12));
}

TEST(Rigid3, MatrixRoundTrip) {
  const Rigid3 t(AxisAngle(Vec3(1, 1, 0), 2.0), Vec3(-1, 2, 3));
  EXPECT_TRUE(testing::PosesNear(Rigid3::FromMatrix4(t.ToMatrix4()), t, 1e-12, 1e-12));
}

TEST(Rigid3, RotationAngleNearZeroAndPi) {
  const auto q = AxisAngle(Vec3(0, 1, 0), 1e-9);
  EXPECT_NEAR(RotationAngle(Eigen::Quaterniond::Identity(), q), 1e-9, 1e-15);
  const auto p = AxisAngle(Vec3(0, 1, 0), std::numbers::pi - 1e-7);
  EXPECT_NEAR(RotationAngle(Eigen::Quaterniond::Identity(), p), std::numbers::pi - 1e-7, 1e-9);
  // q and -q are the same rotation.
  Eigen::Quaterniond neg = q;
  neg.coeffs() *= -1;
  EXPECT_NEAR(RotationAngle(q, neg), 0.0, 1e-15);
}

TEST(Rigid3, LookRotationIsOpenCvCamera) {
  // Looking along world -z with world +y up: camera x = world +x, y = world -y.
  const Mat3 r = LookRotation(Vec3(0, 0, -1), Vec3(0, 1, 0));
  EXPECT_TRUE(testing::VecNear(r.col(0), Vec3(1, 0, 0), 1e-15));
  EXPECT_TRUE(testing::VecNear(r.col(1), Vec3(0, -1, 0), 1e-15));
  EXPECT_TRUE(testing::VecNear(r.col(2), Vec3(0, 0, -1), 1e-15));
  EXPECT_NEAR(r.determinant(), 1.0, 1e-15);
}

}  // namespace
}  // namespace cpsim
