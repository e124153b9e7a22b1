// Shading with known answers (docs/rendering.md, "Materials", "Lights",
// "Environment", "Output"). Units: a directional light's `radiance` is the
// irradiance E on a surface facing it, a point light's is its intensity I
// (E = I cos / d^2), an area light's is its emitted radiance L; the pixel
// value before exposure is outgoing radiance, a Lambert surface of albedo a
// under irradiance E shows a E / pi.
//
// Deterministic cases are checked per pixel. Where the value varies over a
// pixel, the one camera sample (spp = 1) may lie anywhere in the pixel, so the
// expected value is bracketed by the analytic values on a 5 x 5 grid over the
// pixel. Monte Carlo cases are checked against their mean with a tolerance of
// 5 standard errors estimated from the pixels themselves.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>

#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

using testing::EmptyScene;
using testing::kPi;
using testing::PixelRay;

constexpr double kAlbedo = 0.5;

// The camera looks along +z at a quad filling the view at distance z0, its
// normal towards the camera (tilted by `tilt` about x when non-zero).
SceneInstance QuadScene(int w, int h, const Vec3& normal = -Vec3::UnitZ(), double z0 = 1.0) {
  SceneInstance s = EmptyScene(w, h, 60.0);
  s.materials[0].albedo = Vec3::Constant(kAlbedo);
  s.background.push_back(testing::Quad(Vec3(0, 0, z0), normal, Vec3::UnitX(), 3.0, 3.0));
  return s;
}

Light Directional(const Vec3& travel, double e, double angular_radius = 0.0) {
  Light l;
  l.type = Light::Type::kDirectional;
  l.direction = travel.normalized();
  l.radiance = Vec3::Constant(e);
  l.angular_radius = angular_radius;
  return l;
}

RenderedFrame Render(const SceneInstance& s) {
  RenderOptions o;
  o.write_linear = true;
  o.threads = 2;
  return RenderScene(s, o).Render();
}

// Hit point of the camera ray through (x, y) on the plane of quad 0.
Vec3 PlanePoint(const SceneInstance& s, double x, double y) {
  const Primitive& q = s.background[0];
  const Vec3 n = q.object_from_primitive.rotation * Vec3::UnitY();
  const testing::Ray r = PixelRay(s, x, y);
  const auto t = testing::RayPlane(r, q.object_from_primitive.translation, n);
  return r.origin + (t ? *t : 0.0) * r.dir;
}

// Checks every pixel's linear red value against [min, max] of `radiance` over a
// 5 x 5 grid of the pixel (plus a relative slack); returns the largest
// relative excursion.
double CheckBracketed(const SceneInstance& s, const RenderedFrame& f,
                      const std::function<double(const Vec3& p, const Vec3& view)>& radiance) {
  double worst = 0.0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      double lo = 1e300, hi = -1e300;
      for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 5; ++j) {
          const Vec3 p = PlanePoint(s, x - 0.5 + i / 4.0, y - 0.5 + j / 4.0);
          const double v = radiance(p, (PixelRay(s, x, y).origin - p).normalized());
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      }
      const double got = f.LinearAt(x, y).x();
      const double slack = 1e-5 * std::max(1.0, std::abs(hi));
      const double excess = std::max(lo - got, got - hi);
      worst = std::max(worst, excess / std::max(1e-12, std::abs(hi)));
      EXPECT_TRUE(got >= lo - slack && got <= hi + slack)
          << "pixel " << x << "," << y << ": " << got << " not in [" << lo << ", " << hi << "]";
      if (::testing::Test::HasFailure()) return worst;
    }
  }
  return worst;
}

TEST(Shading, LambertUnderDirectionalLightIsAlbedoTimesECosOverPi) {
  for (const Vec3& to_light :
       {Vec3(0, 0, -1), Vec3(0.3, -0.5, -1.0), Vec3(-0.9, 0.2, -0.4), Vec3(1.0, 0, 0.2)}) {
    for (bool shadows : {false, true}) {
      SceneInstance s = QuadScene(40, 30);
      const double e = 2.0;
      s.lights.push_back(Directional(-to_light, e));
      s.settings.shadows = shadows;
      s.settings.exposure = 1.7;
      const RenderedFrame f = Render(s);
      const double cos_t = std::max(0.0, (-Vec3::UnitZ()).dot(to_light.normalized()));
      const double expected = kAlbedo * e * cos_t / kPi;
      const double srgb = testing::LinearToSrgbRef(1.7 * expected) * 255.0;
      for (int y = 0; y < f.height; ++y) {
        for (int x = 0; x < f.width; ++x) {
          const Vec3 v = f.LinearAt(x, y);
          ASSERT_NEAR(v.x(), expected, 1e-6 * std::max(1.0, expected)) << x << "," << y;
          ASSERT_EQ(v.x(), v.y());
          ASSERT_EQ(v.x(), v.z());
          // 8-bit output: round(255 * sRGB(exposure * L)).
          if (std::abs(srgb - std::floor(srgb) - 0.5) > 1e-3) {
            ASSERT_EQ(f.rgb[3 * f.PixelIndex(x, y)], static_cast<int>(std::floor(srgb + 0.5)))
                << x << "," << y;
          }
        }
      }
    }
  }
}

TEST(Shading, BlinnPhongLobeMatchesAnalyticValue) {
  SceneInstance s = QuadScene(48, 36);
  s.materials[0].specular = 0.4;
  s.materials[0].shininess = 8.0;
  const Vec3 to_light = Vec3(0.2, -0.1, -1.0).normalized();
  const double e = 2.0;
  s.lights.push_back(Directional(-to_light, e));
  const RenderedFrame f = Render(s);
  const Vec3 n = -Vec3::UnitZ();
  const double ks = 0.4, sh = 8.0;
  const double worst = CheckBracketed(s, f, [&](const Vec3&, const Vec3& view) {
    const Vec3 h = (to_light + view).normalized();
    const double lobe = ks * (sh + 8) / (8 * kPi) * std::pow(std::max(0.0, n.dot(h)), sh);
    return ((1 - ks) * kAlbedo / kPi + lobe) * e * n.dot(to_light);
  });
  std::printf("Blinn-Phong: largest relative excursion %.2e\n", worst);
}

TEST(Shading, PointLightFollowsInverseSquareLaw) {
  SceneInstance s = QuadScene(48, 36);
  Light l;
  l.type = Light::Type::kPoint;
  l.position = Vec3(0.1, -0.05, 0.6);
  l.radiance = Vec3::Constant(0.5);  // intensity I
  s.lights.push_back(l);
  const RenderedFrame f = Render(s);
  const Vec3 n = -Vec3::UnitZ();
  const double worst = CheckBracketed(s, f, [&](const Vec3& p, const Vec3&) {
    const Vec3 to = l.position - p;
    return kAlbedo / kPi * 0.5 * std::max(0.0, n.dot(to.normalized())) / to.squaredNorm();
  });
  std::printf("point light: largest relative excursion %.2e\n", worst);
}

// Mean over the pixels of rendered / expected - 1 and its standard error.
void RatioStats(const RenderedFrame& f, const std::function<double(int, int)>& expected, double* mean,
                double* std_error) {
  double sum = 0, sum2 = 0;
  long long n = 0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      const double r = f.LinearAt(x, y).x() / expected(x, y) - 1.0;
      sum += r;
      sum2 += r * r;
      ++n;
    }
  }
  *mean = sum / n;
  *std_error = std::sqrt(std::max(0.0, sum2 / n - *mean * *mean) / n);
}

TEST(Shading, SoftSunAndSphericalLightAreUnbiased) {
  // A sun disc of angular radius 0.1 rad keeps E (facing the light) on average;
  // a uniform sphere fully above the horizon irradiates like a point at its
  // centre (E = I cos / d^2 exactly).
  {
    SceneInstance s = QuadScene(64, 48);
    const Vec3 to_light = Vec3(0.3, -0.2, -1.0).normalized();
    s.lights.push_back(Directional(-to_light, 2.0, 0.1));
    s.settings.samples_per_pixel = 4;
    const RenderedFrame f = Render(s);
    const double expected = kAlbedo * 2.0 * (-Vec3::UnitZ()).dot(to_light) / kPi;
    double mean, se;
    RatioStats(
        f, [&](int, int) { return expected; }, &mean, &se);
    EXPECT_LT(std::abs(mean), 5 * se + 1e-6)
        << "mean relative error " << mean << " (standard error " << se << ")";
    EXPECT_GT(se, 0.0);  // the estimator really is random
    std::printf("soft sun: mean relative error %.2e (standard error %.2e)\n", mean, se);
  }
  {
    SceneInstance s = QuadScene(64, 48);
    Light l;
    l.type = Light::Type::kPoint;
    l.position = Vec3(0.05, 0.02, 0.7);
    l.radius = 0.08;
    l.radiance = Vec3::Constant(0.3);
    s.lights.push_back(l);
    s.settings.samples_per_pixel = 4;
    s.settings.light_samples = 4;
    const RenderedFrame f = Render(s);
    const Vec3 n = -Vec3::UnitZ();
    double mean, se;
    RatioStats(
        f,
        [&](int x, int y) {
          const Vec3 to = l.position - PlanePoint(s, x, y);
          return kAlbedo / kPi * 0.3 * n.dot(to.normalized()) / to.squaredNorm();
        },
        &mean, &se);
    // The expected value is taken at the pixel centre, the samples spread over
    // the pixel: allow the pixel-scale variation of the smooth E (< 1e-3 here).
    EXPECT_LT(std::abs(mean), 5 * se + 1e-3) << mean << " +- " << se;
    std::printf("spherical light: mean relative error %.2e (standard error %.2e)\n", mean, se);
  }
}

// Irradiance at p (normal n) from a uniformly emitting polygon of radiance L
// (Lambert's formula): E = L/2 sum_i angle_i (n . unit(v_i x v_{i+1})).
double PolygonIrradiance(const Vec3& p, const Vec3& n, const std::vector<Vec3>& poly, double radiance) {
  double sum = 0.0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec3 a = (poly[i] - p).normalized(), b = (poly[(i + 1) % poly.size()] - p).normalized();
    const Vec3 c = a.cross(b);
    sum += std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * n.dot(c.normalized());
  }
  return 0.5 * radiance * std::abs(sum);
}

TEST(Shading, AreaLightMatchesLambertPolygonFormula) {
  SceneInstance s = QuadScene(48, 36);
  Light l;
  l.type = Light::Type::kArea;
  l.position = Vec3(-0.15, -0.1, 0.6);
  l.edge_u = Vec3(0.3, 0, 0);
  l.edge_v = Vec3(0, 0.2, 0);  // edge_u x edge_v = +z: emits towards the quad
  l.radiance = Vec3::Constant(1.5);
  s.lights.push_back(l);
  s.settings.samples_per_pixel = 4;
  s.settings.light_samples = 8;
  const RenderedFrame f = Render(s);
  const std::vector<Vec3> poly = {l.position, l.position + l.edge_u, l.position + l.edge_u + l.edge_v,
                                  l.position + l.edge_v};
  double mean, se;
  RatioStats(
      f,
      [&](int x, int y) {
        return kAlbedo / kPi * PolygonIrradiance(PlanePoint(s, x, y), -Vec3::UnitZ(), poly, 1.5);
      },
      &mean, &se);
  EXPECT_LT(std::abs(mean), 5 * se + 1e-3) << mean << " +- " << se;
  std::printf("area light: mean relative error %.2e (standard error %.2e)\n", mean, se);
  // Seen from behind (flip the rectangle) it emits nothing.
  std::swap(s.lights[0].edge_u, s.lights[0].edge_v);
  const RenderedFrame back = Render(s);
  for (float v : back.linear_rgb) ASSERT_EQ(v, 0.0f);
}

TEST(Shading, UniformEnvironmentGivesAlbedoTimesRadiance) {
  for (bool ao : {false, true}) {
    SceneInstance s = QuadScene(32, 24, Vec3(0.2, -0.5, -1.0).normalized());
    s.environment.color = Vec3(0.3, 0.2, 0.1);
    s.settings.ambient_occlusion = ao;
    s.settings.samples_per_pixel = 2;
    s.settings.light_samples = 3;
    const RenderedFrame f = Render(s);
    for (int y = 0; y < f.height; ++y) {
      for (int x = 0; x < f.width; ++x) {
        const Vec3 v = f.LinearAt(x, y);
        ASSERT_NEAR(v.x(), kAlbedo * 0.3, 2e-6) << (ao ? "sampled " : "SH ") << x << "," << y;
        ASSERT_NEAR(v.y(), kAlbedo * 0.2, 2e-6);
        ASSERT_NEAR(v.z(), kAlbedo * 0.1, 2e-6);
      }
    }
  }
}

TEST(Shading, EnvironmentMapShProjectionAndSamplingAgree) {
  // L(d) = a + b d_y: SH order 1 represents it exactly, so E(n) = pi a + (2 pi / 3) b n_y.
  const double a = 0.2, b = 0.15;
  auto map = std::make_shared<ImageRgb>();
  map->width = 8;
  map->height = 512;
  for (int j = 0; j < map->height; ++j) {
    const double dy = std::cos(kPi * (j + 0.5) / map->height);
    for (int i = 0; i < map->width; ++i) {
      for (int c = 0; c < 3; ++c) map->rgb.push_back(static_cast<float>(a + b * dy));
    }
  }
  const Vec3 n = Vec3(0.1, -0.6, -0.8).normalized();
  const double expected = kAlbedo / kPi * (kPi * a + 2 * kPi / 3 * b * n.y());
  for (bool ao : {false, true}) {
    SceneInstance s = QuadScene(48, 36, n);
    s.environment.type = Environment::Type::kMap;
    s.environment.map = map;
    s.environment.color = Vec3::Ones();
    s.environment.rotation_y = 0.7;  // irrelevant for a map constant in azimuth
    s.settings.ambient_occlusion = ao;
    s.settings.samples_per_pixel = 4;
    s.settings.light_samples = 4;
    const RenderedFrame f = Render(s);
    double mean, se;
    RatioStats(
        f, [&](int, int) { return expected; }, &mean, &se);
    if (!ao) {
      EXPECT_LT(std::abs(mean), 2e-3) << "SH irradiance " << mean;  // map discretisation
      EXPECT_LT(se, 1e-9);                                          // deterministic
    } else {
      EXPECT_LT(std::abs(mean), 5 * se + 1e-3) << "sampled irradiance " << mean << " +- " << se;
    }
    std::printf("environment map (%s): mean relative error %.2e (standard error %.2e)\n",
                ao ? "sampled" : "SH", mean, se);
  }
}

TEST(Shading, RotatedEnvironmentMapLightsConsistently) {
  // L(d) = a + b m_x, m = the map-frame direction, with the map turned by
  // rotation_y: m = R_y(-rotation_y) d. Linear in d, so
  // E(n) = pi a + (2 pi / 3) b (R_y(-rotation_y) n)_x for both lighting paths.
  const double a = 0.25, b = 0.2, rot = 0.9;
  auto map = std::make_shared<ImageRgb>();
  map->width = 512;
  map->height = 256;
  for (int j = 0; j < map->height; ++j) {
    const double theta = kPi * (j + 0.5) / map->height;
    for (int i = 0; i < map->width; ++i) {
      const double phi = ((i + 0.5) / map->width - 0.5) * 2 * kPi;  // u = 1/2 + atan2(x, -z) / (2 pi)
      const double mx = std::sin(theta) * std::sin(phi);
      for (int c = 0; c < 3; ++c) map->rgb.push_back(static_cast<float>(a + b * mx));
    }
  }
  const Vec3 n = Vec3(0.7, -0.3, -0.6).normalized();
  const Vec3 m = AxisAngle(Vec3::UnitY(), -rot) * n;
  const double expected = kAlbedo / kPi * (kPi * a + 2 * kPi / 3 * b * m.x());
  for (bool ao : {false, true}) {
    SceneInstance s = QuadScene(48, 36, n);
    s.environment.type = Environment::Type::kMap;
    s.environment.map = map;
    s.environment.color = Vec3::Ones();
    s.environment.rotation_y = rot;
    s.settings.ambient_occlusion = ao;
    s.settings.samples_per_pixel = 4;
    s.settings.light_samples = 4;
    const RenderedFrame f = Render(s);
    double mean, se;
    RatioStats(
        f, [&](int, int) { return expected; }, &mean, &se);
    if (!ao) {
      EXPECT_LT(std::abs(mean), 2e-3) << "SH irradiance " << mean;
    } else {
      EXPECT_LT(std::abs(mean), 5 * se + 1e-3) << "sampled irradiance " << mean << " +- " << se;
    }
    std::printf("rotated map (%s): mean relative error %.2e (standard error %.2e)\n", ao ? "sampled" : "SH",
                mean, se);
  }
}

TEST(Shading, BoxShadowDarkensExactlyTheAnalyticShadowRegion) {
  SceneInstance s = QuadScene(120, 90);
  s.intrinsics.fx = s.intrinsics.fy = 150.0;
  const Vec3 to_light = Vec3(-0.5, -0.4, -1.0).normalized();
  const double e = 2.0;
  s.lights.push_back(Directional(-to_light, e));
  const Rigid3 world_from_box(AxisAngle(Vec3(0.3, 1, 0.2).normalized(), 0.6), Vec3(0.05, 0.02, 0.75));
  const Vec3 half(0.08, 0.06, 0.05);
  s.objects.push_back(testing::Object(1, world_from_box, testing::Box(half)));
  const RenderedFrame f = Render(s);
  const double lit = kAlbedo * e * (-Vec3::UnitZ()).dot(to_light) / kPi;
  int n_lit = 0, n_shadow = 0, n_edge = 0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      int shadowed = 0, box_seen = 0;
      for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 5; ++j) {
          const double sx = x - 0.5 + i / 4.0, sy = y - 0.5 + j / 4.0;
          double margin;
          if (testing::RayBox(PixelRay(s, sx, sy), world_from_box, half, &margin)) ++box_seen;
          const Vec3 p = PlanePoint(s, sx, sy);
          if (testing::RayBox(testing::Ray{p, to_light}, world_from_box, half, &margin)) ++shadowed;
        }
      }
      if (box_seen > 0) continue;  // the camera sees the box itself here
      const double v = f.LinearAt(x, y).x();
      if (shadowed == 25) {
        ++n_shadow;
        ASSERT_EQ(v, 0.0) << "pixel " << x << "," << y << " should be in shadow";
      } else if (shadowed == 0) {
        ++n_lit;
        ASSERT_NEAR(v, lit, 1e-6) << "pixel " << x << "," << y << " should be lit";
      } else {
        ++n_edge;  // the shadow boundary crosses this pixel
      }
    }
  }
  EXPECT_GT(n_shadow, 300);
  EXPECT_GT(n_lit, 3000);
  std::printf("shadow: %d shadowed, %d lit, %d boundary pixels\n", n_shadow, n_lit, n_edge);
  // Without shadows the same pixels are lit.
  s.settings.shadows = false;
  const RenderedFrame g = Render(s);
  EXPECT_EQ(g.stats.shadow_rays, 0);
  int relit = 0;
  for (size_t i = 0; i < f.linear_rgb.size(); i += 3)
    relit += (f.linear_rgb[i] == 0.0f && g.linear_rgb[i] > 0.0f);
  EXPECT_GE(relit, n_shadow);
}

TEST(Shading, SensorNoiseHasTheRequestedSpread) {
  // No geometry: every pixel sees the uniform environment, sRGB value s0.
  SceneInstance s = EmptyScene(160, 120);
  s.environment.color = Vec3::Constant(0.2);
  s.settings.noise_sigma = 0.05;
  const RenderedFrame f = Render(s);
  const double s0 = testing::LinearToSrgbRef(0.2);
  double sum = 0, sum2 = 0;
  for (std::uint8_t c : f.rgb) {
    sum += c / 255.0;
    sum2 += (c / 255.0) * (c / 255.0);
  }
  const double n = static_cast<double>(f.rgb.size());
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Rounding to 8 bits adds a uniform error of variance 1/(12 * 255^2).
  const double expected_sd = std::sqrt(0.05 * 0.05 + 1.0 / (12.0 * 255 * 255));
  EXPECT_NEAR(mean, s0, 4 * 0.05 / std::sqrt(n) + 0.5 / 255);
  EXPECT_NEAR(sd, expected_sd, 5 * expected_sd / std::sqrt(2 * n));
  std::printf("noise: mean %.5f (expected %.5f), sd %.5f (expected %.5f)\n", mean, s0, sd, expected_sd);
  // Without noise every code is the same.
  s.settings.noise_sigma = 0.0;
  const RenderedFrame g = Render(s);
  for (std::uint8_t c : g.rgb) ASSERT_EQ(c, static_cast<int>(std::floor(s0 * 255 + 0.5)));
}

TEST(Shading, BlurIsAGaussianOfTheLinearImage) {
  // A lit quad covering the left part of the view; black beyond.
  SceneInstance s = EmptyScene(64, 48, 60.0);
  s.background.push_back(testing::Quad(Vec3(-0.43, 0, 1), -Vec3::UnitZ(), Vec3::UnitX(), 0.5, 3.0));
  s.lights.push_back(Directional(Vec3::UnitZ(), 2.0));
  s.settings.samples_per_pixel = 4;
  s.settings.blur_sigma = 1.5;
  const RenderedFrame f = Render(s);  // linear_rgb is before the blur
  const int w = f.width, h = f.height, r = 5;
  std::vector<double> k(2 * r + 1);
  double ks = 0;
  for (int i = -r; i <= r; ++i) ks += (k[i + r] = std::exp(-0.5 * i * i / (1.5 * 1.5)));
  int differ = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double acc = 0;
      for (int j = -r; j <= r; ++j) {
        for (int i = -r; i <= r; ++i) {
          const int xx = std::clamp(x + i, 0, w - 1), yy = std::clamp(y + j, 0, h - 1);
          acc += k[i + r] * k[j + r] * f.LinearAt(xx, yy).x();
        }
      }
      const int expected =
          static_cast<int>(std::floor(testing::LinearToSrgbRef(acc / (ks * ks)) * 255 + 0.5));
      const int got = f.rgb[3 * f.PixelIndex(x, y)];
      ASSERT_LE(std::abs(got - expected), 1) << x << "," << y;
      differ += got != expected;
    }
  }
  EXPECT_LT(differ, w * h / 20);
}

}  // namespace
}  // namespace cpsim::sim
