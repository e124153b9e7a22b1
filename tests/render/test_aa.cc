// Stratified anti-aliasing (docs/rendering.md, "Anti-aliasing"): a lit quad
// edge over a black background. With N multi-jittered samples every vertical
// and horizontal strip of width 1/N holds exactly one sample, so the estimated
// coverage of a pixel cut by an axis-aligned edge is within 1/N of the
// analytic coverage; for an edge at any angle, at most (columns + rows - 1)
// grid cells are cut, so the error is below (columns + rows - 1)/N. (Plain
// random sampling fails these bounds: its error has standard deviation
// sqrt(c (1 - c) / N), 2/N at N = 16 and c = 1/2.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/render/sampling.h"
#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

constexpr double kF = 100.0;

// Camera at the origin looking along +z; a lit quad at z = 1 whose edge passes
// through image point `edge_px` with the direction `angle` (radians from the
// image y axis); the quad lies on the side of smaller x' (edge-frame) and
// covers everything else in view.
SceneInstance EdgeScene(int spp, const Vec2& edge_px, double angle, int w = 24, int h = 24) {
  SceneInstance s = testing::EmptyScene(w, h, kF);
  s.settings.samples_per_pixel = spp;
  // Edge point in the z = 1 plane.
  const Vec3 p((edge_px.x() - s.intrinsics.cx) / kF, (edge_px.y() - s.intrinsics.cy) / kF, 1.0);
  const Vec3 across(std::cos(angle), -std::sin(angle), 0.0);  // towards the uncovered side
  const double half = 5.0;
  // Quad normal -z (towards the camera); local x = across, so the quad spans
  // [-half, half] along `across` around a centre half a width behind the edge.
  s.background.push_back(testing::Quad(p - half * across, -Vec3::UnitZ(), across, half, half));
  Light l;
  l.type = Light::Type::kDirectional;
  l.direction = Vec3::UnitZ();
  l.radiance = Vec3::Constant(2.0);
  s.lights.push_back(l);
  return s;
}

// Area of the unit pixel square centred at (x, y) on the side
// (q - e) . across <= 0 of the line through e.
double Coverage(double x, double y, const Vec2& e, const Vec2& across) {
  // Clip the square (Sutherland-Hodgman against one half-plane), then shoelace.
  std::vector<Vec2> poly = {{x - 0.5, y - 0.5}, {x + 0.5, y - 0.5}, {x + 0.5, y + 0.5}, {x - 0.5, y + 0.5}};
  std::vector<Vec2> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 a = poly[i], b = poly[(i + 1) % poly.size()];
    const double da = (a - e).dot(across), db = (b - e).dot(across);
    if (da <= 0) out.push_back(a);
    if ((da < 0) != (db < 0) && da != db) out.push_back(a + (b - a) * (da / (da - db)));
  }
  double area = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    const Vec2 a = out[i], b = out[(i + 1) % out.size()];
    area += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * std::abs(area);
}

// Largest |estimated - analytic| coverage over the pixels the edge cuts.
double MaxCoverageError(int spp, const Vec2& edge_px, double angle, int* cut_pixels) {
  const SceneInstance s = EdgeScene(spp, edge_px, angle);
  RenderOptions o;
  o.write_linear = true;
  const RenderedFrame f = RenderScene(s, o).Render();
  const double full = 0.5 * 2.0 / testing::kPi;  // albedo E / pi
  const Vec2 across(std::cos(angle), -std::sin(angle));
  double worst = 0;
  *cut_pixels = 0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      const double c = Coverage(x, y, edge_px, across);
      const double got = f.LinearAt(x, y).x() / full;
      if (c > 0 && c < 1) {
        ++*cut_pixels;
        worst = std::max(worst, std::abs(got - c));
      } else {
        EXPECT_NEAR(got, c, 1e-6) << "uncut pixel " << x << "," << y;
      }
    }
  }
  return worst;
}

TEST(AntiAliasing, AxisAlignedEdgeCoverageWithinOneOverN) {
  for (int n : {1, 2, 3, 4, 5, 6, 8, 9, 12, 16}) {
    for (double frac : {0.1, 0.37, 0.5, 0.83}) {
      for (double angle : {0.0, testing::kPi / 2}) {  // vertical and horizontal edges
        int cut = 0;
        const double err = MaxCoverageError(n, Vec2(11.5 + frac, 11.5 + frac), angle, &cut);
        EXPECT_EQ(cut, 24);
        EXPECT_LT(err, 1.0 / n + 1e-5) << "N = " << n << ", edge at +" << frac << ", angle " << angle;
      }
    }
  }
}

TEST(AntiAliasing, SlantedEdgeCoverageWithinGridBound) {
  double worst_ratio = 0;
  for (int n : {1, 4, 6, 9, 16}) {
    const auto [cols, rows] = StratificationGrid(n);
    const double bound = static_cast<double>(cols + rows - 1) / n;
    for (double angle : {0.3, 0.7854, 1.2}) {
      int cut = 0;
      const double err = MaxCoverageError(n, Vec2(11.7, 12.2), angle, &cut);
      EXPECT_GT(cut, 24);
      EXPECT_LT(err, bound + 1e-5) << "N = " << n << ", angle " << angle;
      worst_ratio = std::max(worst_ratio, err / bound);
    }
  }
  std::printf("slanted edges: largest error / bound = %.3f\n", worst_ratio);
}

TEST(AntiAliasing, SixteenSamplesBeatOne) {
  // Same edge: the worst coverage error shrinks with N (1 sample is 0/1).
  int cut = 0;
  const double e1 = MaxCoverageError(1, Vec2(11.9, 12.3), 0.4, &cut);
  const double e16 = MaxCoverageError(16, Vec2(11.9, 12.3), 0.4, &cut);
  EXPECT_GT(e1, 0.3);
  EXPECT_LT(e16, 7.0 / 16 + 1e-5);
  EXPECT_LT(e16, e1);
}

}  // namespace
}  // namespace cpsim::sim
