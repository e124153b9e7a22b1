// Visible fraction and truncation (docs/rendering.md, "Ground-truth queries"):
// a fronto-parallel square behind a smaller one, rendered alone and together.
//
// Pixel-boundary tolerance. A pixel counts when its centre ray hits. For an
// axis-aligned rectangle of projected size Lx x Ly the count is exactly
// nx * ny with n = the number of integers in the projected interval, and
// |n - L| < 1, so |nx ny - Lx Ly| < Lx + Ly + 1 (half the perimeter plus one).
// For any convex shape of perimeter P (pixels) only pixels whose square meets
// the boundary can be miscounted (each by at most 1), and those squares lie in
// the band of half-width sqrt(2) around the boundary, whose area is at most
// 2 sqrt(2) P + 2 pi: |N - A| <= 2 sqrt(2) P + 2 pi.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

constexpr double kF = 400.0;

// Number of integers i with lo <= i <= hi.
long long IntegersIn(double lo, double hi) {
  return std::max(0LL, static_cast<long long>(std::floor(hi)) - static_cast<long long>(std::ceil(lo)) + 1);
}

struct Square {
  double x, y, z, half;  // centre (camera = world frame) and half side, metres
  double angle = 0.0;    // rotation about the optical axis
};

SceneInstance TwoSquares(const Square& back, const Square& front) {
  SceneInstance s = testing::EmptyScene(240, 200, kF);
  for (const Square& q : {back, front}) {
    const Vec3 x_hint(std::cos(q.angle), std::sin(q.angle), 0.0);
    const Primitive p = testing::Quad(Vec3::Zero(), -Vec3::UnitZ(), x_hint, q.half, q.half);
    s.objects.push_back(testing::Object(static_cast<int>(s.objects.size()) + 1,
                                        Rigid3(Eigen::Quaterniond::Identity(), Vec3(q.x, q.y, q.z)), p));
  }
  return s;
}

// Projected interval of a square along one image axis.
void Interval(const SceneInstance& s, double centre, double half, double z, double c, double* lo,
              double* hi) {
  (void)s;
  *lo = kF * (centre - half) / z + c;
  *hi = kF * (centre + half) / z + c;
}

TEST(Visibility, SquareBehindSmallerSquareAxisAligned) {
  const Square back{0.0123, -0.0211, 2.0, 0.2513};  // 100.52 px side
  const Square front{0.0410, 0.0330, 1.5, 0.0617};  // 32.9 px side, inside the back square's image
  const SceneInstance s = TwoSquares(back, front);
  const double cx = s.intrinsics.cx, cy = s.intrinsics.cy;
  double bx0, bx1, by0, by1, fx0, fx1, fy0, fy1;
  Interval(s, back.x, back.half, back.z, cx, &bx0, &bx1);
  Interval(s, back.y, back.half, back.z, cy, &by0, &by1);
  Interval(s, front.x, front.half, front.z, cx, &fx0, &fx1);
  Interval(s, front.y, front.half, front.z, cy, &fy0, &fy1);
  // No pixel centre within 1e-3 px of an edge (the count is then unambiguous).
  for (double e : {bx0, bx1, by0, by1, fx0, fx1, fy0, fy1}) {
    ASSERT_GT(std::abs(e - std::round(e)), 1e-3) << e;
  }
  ASSERT_TRUE(fx0 > bx0 && fx1 < bx1 && fy0 > by0 && fy1 < by1);
  const long long n_back = IntegersIn(bx0, bx1) * IntegersIn(by0, by1);
  const long long n_front = IntegersIn(fx0, fx1) * IntegersIn(fy0, fy1);

  const RenderScene rs(s);
  const RenderedFrame f = rs.Render();
  const PixelRegion all{0, 0, s.intrinsics.width, s.intrinsics.height};
  const AloneResult back_alone = rs.RenderAlone(0, all);
  const AloneResult front_alone = rs.RenderAlone(1, all);
  EXPECT_EQ(back_alone.hit_pixels, n_back);
  EXPECT_EQ(front_alone.hit_pixels, n_front);
  EXPECT_EQ(f.visible_pixels[0], n_back - n_front);
  EXPECT_EQ(f.visible_pixels[1], n_front);
  // Bounds of the hit pixels.
  EXPECT_EQ(back_alone.x_min, static_cast<int>(std::ceil(bx0)));
  EXPECT_EQ(back_alone.x_max, static_cast<int>(std::floor(bx1)));
  EXPECT_EQ(back_alone.y_min, static_cast<int>(std::ceil(by0)));
  EXPECT_EQ(back_alone.y_max, static_cast<int>(std::floor(by1)));

  // Against the areas: A = projected area in pixels.
  const double a_back = (bx1 - bx0) * (by1 - by0), a_front = (fx1 - fx0) * (fy1 - fy0);
  const double e_back = (bx1 - bx0) + (by1 - by0) + 1, e_front = (fx1 - fx0) + (fy1 - fy0) + 1;
  EXPECT_LE(std::abs(n_back - a_back), e_back);
  EXPECT_LE(std::abs(n_front - a_front), e_front);
  const double fraction = static_cast<double>(f.visible_pixels[0]) / back_alone.hit_pixels;
  const double analytic = 1.0 - a_front / a_back;
  // f - f_true = (A_f dN_b - dN_f A_b) / (A_b N_b): bounded by the count tolerances.
  const double tol = (a_front * e_back + e_front * a_back) / (a_back * (a_back - e_back));
  EXPECT_NEAR(fraction, analytic, tol);
  std::printf("visible fraction %.6f, analytic %.6f, |diff| %.2e, tolerance %.2e\n", fraction, analytic,
              std::abs(fraction - analytic), tol);
}

TEST(Visibility, RotatedSquaresAgainstAreasAndAloneCounts) {
  const Square back{-0.011, 0.017, 2.0, 0.25, 0.5236};
  const Square front{0.02, -0.015, 1.5, 0.06, 0.5236};
  const SceneInstance s = TwoSquares(back, front);
  const RenderScene rs(s);
  const RenderedFrame f = rs.Render();
  const PixelRegion all{0, 0, s.intrinsics.width, s.intrinsics.height};
  const long long n_back = rs.RenderAlone(0, all).hit_pixels;
  const long long n_front = rs.RenderAlone(1, all).hit_pixels;
  // The front square's image lies inside the back square's, and both passes
  // trace the very same pixel-centre rays: the counts agree exactly.
  EXPECT_EQ(f.visible_pixels[1], n_front);
  EXPECT_EQ(f.visible_pixels[0], n_back - n_front);
  const double side_back = 2 * kF * back.half / back.z, side_front = 2 * kF * front.half / front.z;
  const double a_back = side_back * side_back, a_front = side_front * side_front;
  const double e_back = 2 * std::sqrt(2.0) * 4 * side_back + 2 * testing::kPi;
  const double e_front = 2 * std::sqrt(2.0) * 4 * side_front + 2 * testing::kPi;
  EXPECT_LE(std::abs(n_back - a_back), e_back);
  EXPECT_LE(std::abs(n_front - a_front), e_front);
  const double fraction = static_cast<double>(f.visible_pixels[0]) / n_back;
  const double tol = (a_front * e_back + e_front * a_back) / (a_back * (a_back - e_back));
  EXPECT_NEAR(fraction, 1.0 - a_front / a_back, tol);
  std::printf("rotated: N_back %lld (A %.1f), N_front %lld (A %.1f), fraction %.5f vs %.5f\n", n_back, a_back,
              n_front, a_front, fraction, 1.0 - a_front / a_back);
}

TEST(Visibility, UnoccludedCurvedObjectsCountTheSameAlone) {
  // Separated curved objects on a ground plane, seen from above at an angle:
  // none occludes another, so the pixels showing each object are exactly the
  // pixels where it is hit when rendered alone (both passes trace the same rays).
  SceneInstance s = testing::EmptyScene(160, 120, 150.0);
  const Vec3 eye(0.2, 1.2, 1.0);
  s.cam_from_world = Rigid3(LookRotation(Vec3(0, 0, 0) - eye, Vec3::UnitY()), eye).Inverse();
  s.background.push_back(testing::Quad(Vec3::Zero(), Vec3::UnitY(), Vec3::UnitX(), 2, 2));
  const Primitive::Type types[] = {Primitive::Type::kSphere, Primitive::Type::kCylinder,
                                   Primitive::Type::kTorus, Primitive::Type::kCapsule,
                                   Primitive::Type::kFrustum};
  for (int i = 0; i < 5; ++i) {
    Primitive p;
    p.type = types[i];
    p.radius = 0.06;
    p.radius_top = 0.02;
    p.minor_radius = 0.02;
    p.half_height = 0.05;
    s.objects.push_back(testing::Object(
        10 + i,
        Rigid3(AxisAngle(Vec3(1, 0, 1).normalized(), 0.3 * i), Vec3(-0.4 + 0.2 * i, 0.1, 0.05 * (i % 2))),
        p));
  }
  const RenderScene rs(s);
  const RenderedFrame f = rs.Render();
  for (int i = 0; i < 5; ++i) {
    const AloneResult a = rs.RenderAlone(i, PixelRegion{-10, -10, f.width + 10, f.height + 10});
    EXPECT_GT(a.hit_pixels, 50) << i;
    EXPECT_EQ(a.hit_pixels, a.hit_pixels_in_image) << i;
    EXPECT_EQ(f.visible_pixels[i], a.hit_pixels) << "object " << i;
  }
}

TEST(Visibility, TruncatedSquareCountsOutsideTheImage) {
  // The back square straddles the right image border; no front square.
  const Square back{0.55, 0.0313, 2.0, 0.25};
  SceneInstance s = TwoSquares(back, Square{0.0, 0.0, 1.5, 0.01});
  s.objects.pop_back();
  const double cx = s.intrinsics.cx, cy = s.intrinsics.cy;
  double x0, x1, y0, y1;
  Interval(s, back.x, back.half, back.z, cx, &x0, &x1);
  Interval(s, back.y, back.half, back.z, cy, &y0, &y1);
  const int w = s.intrinsics.width;
  ASSERT_LT(x0, w - 1);
  ASSERT_GT(x1, w);
  const long long rows = IntegersIn(y0, y1);
  const long long total = IntegersIn(x0, x1) * rows;
  const long long inside = IntegersIn(x0, w - 1) * rows;
  const RenderScene rs(s);
  // A region generously around the projected square, beyond the image.
  const PixelRegion region{static_cast<int>(std::floor(x0)) - 3, static_cast<int>(std::floor(y0)) - 3,
                           static_cast<int>(std::ceil(x1)) + 3, static_cast<int>(std::ceil(y1)) + 3};
  const AloneResult a = rs.RenderAlone(0, region);
  EXPECT_EQ(a.hit_pixels, total);
  EXPECT_EQ(a.hit_pixels_in_image, inside);
  EXPECT_EQ(a.x_max, static_cast<int>(std::floor(x1)));
  EXPECT_GT(a.x_max, w - 1);
  EXPECT_EQ(rs.Render().visible_pixels[0], inside);
  const double truncation = 1.0 - static_cast<double>(a.hit_pixels_in_image) / a.hit_pixels;
  const double analytic = (x1 - (w - 0.5)) / (x1 - x0);  // area beyond the image edge x = W - 1/2
  EXPECT_NEAR(truncation, analytic, 1.0 / (x1 - x0) + 1e-9);
  // An empty region, and a region that misses the square.
  EXPECT_EQ(rs.RenderAlone(0, PixelRegion{5, 5, 5, 9}).hit_pixels, 0);
  EXPECT_FALSE(rs.RenderAlone(0, PixelRegion{0, 0, 10, 10}).Any());
  EXPECT_TRUE(rs.RenderAlone(0, PixelRegion{0, 0, 10, 10}).Bounds().Empty());
  EXPECT_THROW(rs.RenderAlone(1, region), InputError);
  EXPECT_THROW(rs.RenderAlone(0, PixelRegion{0, 0, 1 << 14, 1 << 14}), InputError);
  EXPECT_THROW(rs.RenderAlone(0, PixelRegion{10, 0, 5, 5}), InputError);
}

// RenderOptions::object_pixels_only against the full geometry-only pass: the
// same counts and the same id and depth at every pixel that shows an object,
// with fewer pixel-centre rays: only the 4 x 4 blocks whose rays' cone meets
// an object's bounding box are traced (an object behind the camera needs none,
// one that crosses the camera plane only the blocks it can show in).
void ExpectObjectPixelsAsFullPass(const SceneInstance& s, long long* rays_full, long long* rays_only) {
  RenderOptions full;
  full.geometry_only = true;
  RenderOptions only = full;
  only.object_pixels_only = true;
  const RenderedFrame a = RenderScene(s, full).Render();
  const RenderedFrame b = RenderScene(s, only).Render();
  ASSERT_EQ(a.visible_pixels, b.visible_pixels);
  ASSERT_EQ(a.instance_id.size(), b.instance_id.size());
  long long object_pixels = 0;
  for (size_t i = 0; i < a.instance_id.size(); ++i) {
    if (a.instance_id[i] != 0 || b.instance_id[i] != 0) {
      ++object_pixels;
      ASSERT_EQ(a.instance_id[i], b.instance_id[i]) << "pixel " << i;
      ASSERT_EQ(a.depth[i], b.depth[i]) << "pixel " << i;
    }
  }
  EXPECT_GT(object_pixels, 0);
  *rays_full = a.stats.pixel_centre_rays;
  *rays_only = b.stats.pixel_centre_rays;
}

TEST(Visibility, ObjectPixelsOnlyCountsAsTheFullPass) {
  // Two squares (one partly occluding the other) in front of a background wall
  // that fills the image: the wall's pixels need no ray.
  const Square back{0.0123, -0.0211, 2.0, 0.2513};
  const Square front{0.0410, 0.0330, 1.5, 0.0617};
  SceneInstance s = TwoSquares(back, front);
  s.background.push_back(testing::Quad(Vec3(0, 0, 4.0), -Vec3::UnitZ(), Vec3::UnitX(), 5.0, 5.0));
  long long full = 0, only = 0;
  ExpectObjectPixelsAsFullPass(s, &full, &only);
  EXPECT_EQ(full, static_cast<long long>(s.intrinsics.width) * s.intrinsics.height);
  // The back square's 101 px side plus slack, in 4 x 4 blocks: at most 112^2.
  EXPECT_LE(only, 112 * 112);
  EXPECT_GT(only, 100 * 100);
  // An object behind the camera only: no ray can hit it, none is traced.
  SceneInstance behind = testing::EmptyScene(64, 48, kF);
  behind.objects.push_back(
      testing::Object(1, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0, 0, -1.0)),
                      testing::Quad(Vec3::Zero(), -Vec3::UnitZ(), Vec3::UnitX(), 0.2, 0.2)));
  RenderOptions o;
  o.geometry_only = o.object_pixels_only = true;
  const RenderedFrame f = RenderScene(behind, o).Render();
  EXPECT_EQ(f.stats.pixel_centre_rays, 0);
  EXPECT_EQ(f.visible_pixels[0], 0);
}

TEST(Visibility, ObjectPixelsOnlyWithAnObjectAcrossTheCameraPlane) {
  // A long bar from behind the camera to far in front, seen at the image's
  // left: its bounds straddle z = 0 (their projection is unbounded), yet only
  // the blocks in the cone of which it lies are traced, and the counts equal
  // the full pass.
  SceneInstance s = testing::EmptyScene(96, 80, kF);
  s.objects.push_back(testing::Object(1, Rigid3(Eigen::Quaterniond::Identity(), Vec3(-0.15, 0.0, 1.0)),
                                      testing::Box(Vec3(0.02, 0.02, 2.0))));
  s.objects.push_back(testing::Object(2, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0.05, 0.02, 1.2)),
                                      testing::Box(Vec3(0.03, 0.03, 0.03))));
  long long full = 0, only = 0;
  ExpectObjectPixelsAsFullPass(s, &full, &only);
  EXPECT_LT(only, full / 2);
  EXPECT_GT(only, full / 8);
  // Without the bar only the small box's blocks are traced.
  s.objects.erase(s.objects.begin());
  ExpectObjectPixelsAsFullPass(s, &full, &only);
  EXPECT_LT(only, full / 4);
}

TEST(Visibility, ObjectPixelsOnlyNeedsGeometryOnly) {
  RenderOptions o;
  o.object_pixels_only = true;
  EXPECT_THROW(o.Check(), InputError);
  o.geometry_only = true;
  EXPECT_NO_THROW(o.Check());
}

}  // namespace
}  // namespace cpsim::sim
