#include <gtest/gtest.h>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

TEST(Intrinsics, ProjectsKnownPoints) {
  Intrinsics k{500.0, 400.0, 320.0, 240.0, 640, 480};
  // On the optical axis: the principal point.
  EXPECT_TRUE(testing::VecNear(k.Project(Vec3(0, 0, 3)), Vec2(320, 240), 1e-12));
  // x = 1, z = 2: u = 500 * 0.5 + 320 = 570; y = -0.5, z = 2: v = 400 * -0.25 + 240 = 140.
  EXPECT_TRUE(testing::VecNear(k.Project(Vec3(1.0, -0.5, 2.0)), Vec2(570, 140), 1e-12));
  // Scaling a point about the camera centre keeps its projection.
  EXPECT_TRUE(testing::VecNear(k.Project(Vec3(0.3, 0.2, 1.7)), k.Project(Vec3(0.6, 0.4, 3.4)), 1e-12));
}

TEST(Intrinsics, UnprojectInvertsProject) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const Vec3 p(0.12, -0.31, 1.9);
  const Vec3 ray = k.Unproject(k.Project(p));
  EXPECT_TRUE(testing::VecNear(ray * p.z(), p, 1e-12));
}

TEST(Intrinsics, ObjectronPortraitValues) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  EXPECT_EQ(k.width, 600);
  EXPECT_EQ(k.height, 800);
  EXPECT_DOUBLE_EQ(k.fx, 663.03);
  EXPECT_DOUBLE_EQ(k.cy, 395.00);
}

TEST(Intrinsics, PixelConventionCentreAtInteger) {
  const Intrinsics k{100, 100, 1.5, 1.5, 4, 4};
  // Pixel (0,0) covers [-0.5, 0.5); the image spans [-0.5, 3.5).
  EXPECT_TRUE(k.Contains(Vec2(-0.5, -0.5)));
  EXPECT_TRUE(k.Contains(Vec2(3.49, 3.49)));
  EXPECT_FALSE(k.Contains(Vec2(3.5, 0)));
  EXPECT_FALSE(k.Contains(Vec2(0, -0.51)));
}

TEST(Intrinsics, CheckRejectsDegenerate) {
  Intrinsics k = Intrinsics::ObjectronPortrait();
  EXPECT_NO_THROW(k.Check("f.json"));
  k.fx = 0;
  EXPECT_THROW(k.Check("f.json"), InputError);
  k = Intrinsics::ObjectronPortrait();
  k.cy = std::nan("");
  EXPECT_THROW(k.Check("f.json"), InputError);
  k = Intrinsics::ObjectronPortrait();
  k.width = 100000;
  k.height = 100000;
  try {
    k.Check("f.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("width/height"), std::string::npos);
  }
}

}  // namespace
}  // namespace cpsim
