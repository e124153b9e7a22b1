// Instance ids agree with geometry (docs/rendering.md, "Outputs"): the pixel
// at the projection of the centre of a visible box face shows that box; a
// ground-plane point projects to a pixel whose centre ray meets the plane next
// to it, with the analytic depth; FirstHit agrees.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

using testing::PixelRay;

struct BoxSpec {
  int id;
  Rigid3 world_from_box;
  Vec3 half;
};

class IdsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    s_ = testing::EmptyScene(200, 150, 180.0);
    eye_ = Vec3(0.4, 1.0, 1.6);
    s_.cam_from_world = Rigid3(LookRotation(Vec3(0, 0.1, 0) - eye_, Vec3::UnitY()), eye_).Inverse();
    s_.background.push_back(testing::Quad(Vec3::Zero(), Vec3::UnitY(), Vec3::UnitX(), 3.0, 3.0));
    const Vec3 h1(0.10, 0.08, 0.12), h2(0.07, 0.15, 0.07), h3(0.12, 0.05, 0.09);
    boxes_ = {{3, Rigid3(AxisAngle(Vec3::UnitY(), 0.3), Vec3(-0.4, h1.y(), 0.0)), h1},
              {9, Rigid3(AxisAngle(Vec3::UnitY(), -0.5), Vec3(0.0, h2.y(), -0.35)), h2},
              {4, Rigid3(AxisAngle(Vec3::UnitY(), 1.1), Vec3(0.4, h3.y(), 0.1)), h3}};
    for (const auto& b : boxes_)
      s_.objects.push_back(testing::Object(b.id, b.world_from_box, testing::Box(b.half)));
  }

  // First box the segment eye -> point crosses before `point` (index), or -1.
  int Occluder(const Vec3& point, int ignore) const {
    testing::Ray r{eye_, point - eye_};
    for (int i = 0; i < static_cast<int>(boxes_.size()); ++i) {
      if (i == ignore) continue;
      double margin;
      const auto t = testing::RayBox(r, boxes_[i].world_from_box, boxes_[i].half, &margin);
      if (t && *t < 1.0 - 1e-9) return i;
    }
    return -1;
  }

  SceneInstance s_;
  Vec3 eye_;
  std::vector<BoxSpec> boxes_;
};

TEST_F(IdsTest, FaceCentresShowTheirBox) {
  const RenderedFrame f = RenderScene(s_).Render();
  int checked = 0;
  for (int b = 0; b < static_cast<int>(boxes_.size()); ++b) {
    const BoxSpec& box = boxes_[b];
    for (int axis = 0; axis < 3; ++axis) {
      for (int sign : {-1, 1}) {
        Vec3 local = Vec3::Zero();
        local[axis] = sign * box.half[axis];
        Vec3 normal_local = Vec3::Zero();
        normal_local[axis] = sign;
        const Vec3 c = box.world_from_box * local;
        const Vec3 n = box.world_from_box.rotation * normal_local;
        const double facing = n.dot((eye_ - c).normalized());
        if (facing < 0.25 || Occluder(c, b) >= 0) continue;  // back face, grazing or hidden
        const Vec2 px = s_.intrinsics.Project(s_.cam_from_world * c);
        const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
        ASSERT_TRUE(x >= 0 && y >= 0 && x < f.width && y < f.height);
        EXPECT_EQ(f.instance_id[f.PixelIndex(x, y)], static_cast<unsigned>(box.id))
            << "box " << box.id << " face " << axis << (sign > 0 ? "+" : "-") << " at pixel " << x << ","
            << y;
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 6);  // at least two faces of each box
}

TEST_F(IdsTest, GroundPointsProjectWhereTheirRayMeetsThePlane) {
  const RenderScene rs(s_);
  const RenderedFrame f = rs.Render();
  int checked = 0;
  for (double gx = -1.0; gx <= 1.0; gx += 0.0625) {
    for (double gz = -1.0; gz <= 1.0; gz += 0.0625) {
      const Vec3 X(gx, 0.0, gz);
      if (Occluder(X, -1) >= 0) continue;
      const Vec3 xc = s_.cam_from_world * X;
      if (xc.z() <= 0) continue;
      const Vec2 px = s_.intrinsics.Project(xc);
      const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
      if (x < 0 || y < 0 || x >= f.width || y >= f.height) continue;
      // The ray through that pixel's centre (at most half a pixel from X's image).
      const testing::Ray ray = PixelRay(s_, x, y);
      const auto t = testing::RayPlane(ray, Vec3::Zero(), Vec3::UnitY());
      ASSERT_TRUE(t.has_value());
      const Vec3 P = ray.origin + *t * ray.dir;
      if (Occluder(P, -1) >= 0) continue;
      const size_t i = f.PixelIndex(x, y);
      EXPECT_EQ(f.instance_id[i], 0u) << x << "," << y;
      EXPECT_NEAR(f.depth[i], *t, 1e-5) << x << "," << y;
      // |P - X| is bounded by the plane footprint of half a pixel diagonal:
      // (sqrt(2)/2) * depth / f / cos(incidence).
      const double cos_inc = std::abs(ray.dir.normalized().y());
      const double bound = std::sqrt(0.5) * (*t) / s_.intrinsics.fx / cos_inc * ray.dir.norm();
      EXPECT_LE((P - X).norm(), bound) << x << "," << y;
      // FirstHit from the eye towards X: background, at X.
      const HitResult h = rs.FirstHit(eye_, X - eye_);
      ASSERT_TRUE(h.hit);
      EXPECT_EQ(h.object_index, -1);
      EXPECT_EQ(h.instance_id, 0);
      EXPECT_NEAR(h.t, (X - eye_).norm(), 1e-5);
      EXPECT_LT((h.point - X).norm(), 1e-5);
      EXPECT_LT((h.normal - Vec3::UnitY()).norm(), 1e-6);
      ++checked;
    }
  }
  EXPECT_GT(checked, 300);
}

TEST_F(IdsTest, FirstHitSeesBoxesAndFirstHitAloneIgnoresOthers) {
  const RenderScene rs(s_);
  // Aim at the centre of box 0's top face.
  const Vec3 top = boxes_[0].world_from_box * Vec3(0, boxes_[0].half.y(), 0);
  const HitResult h = rs.FirstHit(eye_, top - eye_);
  ASSERT_TRUE(h.hit);
  EXPECT_EQ(h.object_index, 0);
  EXPECT_EQ(h.instance_id, 3);
  EXPECT_EQ(h.primitive_index, 0);
  EXPECT_NEAR(h.t, (top - eye_).norm(), 1e-5);
  EXPECT_LT((h.normal - Vec3::UnitY()).norm(), 1e-6);
  // t_max before the box: nothing.
  EXPECT_FALSE(rs.FirstHit(eye_, top - eye_, 0.5 * (top - eye_).norm()).hit);
  // Box 1 alone does not see box 0; the ground is not part of any object.
  EXPECT_FALSE(rs.FirstHitAlone(1, eye_, top - eye_).hit);
  const HitResult alone = rs.FirstHitAlone(0, eye_, top - eye_);
  ASSERT_TRUE(alone.hit);
  EXPECT_NEAR(alone.t, h.t, 1e-6);
  // Upwards into the empty sky: no hit.
  EXPECT_FALSE(rs.FirstHit(eye_, Vec3(0, 1, 0)).hit);
  EXPECT_THROW(rs.FirstHitAlone(3, eye_, top - eye_), InputError);
  EXPECT_THROW(rs.FirstHit(eye_, Vec3::Zero()), InputError);
}

}  // namespace
}  // namespace cpsim::sim
