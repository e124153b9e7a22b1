// Sampling primitives, the sRGB encoder and textures (sim/render/sampling.h,
// sim/render/texture.h).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <set>
#include <vector>

#include "pipeline/core/random.h"
#include "sim/render/sampling.h"
#include "sim/render/texture.h"

namespace cpsim::sim {
namespace {

TEST(Sampling, MultiJitteredIsStratifiedThreeWays) {
  for (int n = 1; n <= 40; ++n) {
    const auto [cols, rows] = StratificationGrid(n);
    ASSERT_EQ(cols * rows, n);
    ASSERT_LE(rows, cols);
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(SeedFor(99, "mj", {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)}));
      std::vector<float> xy(2 * n);
      MultiJitteredSamples(n, rng, xy.data());
      std::set<int> strips_x, strips_y, cells;
      for (int s = 0; s < n; ++s) {
        const float x = xy[2 * s], y = xy[2 * s + 1];
        ASSERT_GE(x, 0.0f);
        ASSERT_LT(x, 1.0f);
        ASSERT_GE(y, 0.0f);
        ASSERT_LT(y, 1.0f);
        strips_x.insert(static_cast<int>(x * n));
        strips_y.insert(static_cast<int>(y * n));
        const int cx = static_cast<int>(x * cols), cy = static_cast<int>(y * rows);
        cells.insert(cy * cols + cx);
        // Sample s sits in cell (s % cols, s / cols).
        ASSERT_EQ(cx, s % cols);
        ASSERT_EQ(cy, s / cols);
      }
      ASSERT_EQ(static_cast<int>(strips_x.size()), n) << "n = " << n;
      ASSERT_EQ(static_cast<int>(strips_y.size()), n) << "n = " << n;
      ASSERT_EQ(static_cast<int>(cells.size()), n) << "n = " << n;
    }
  }
  EXPECT_EQ(StratificationGrid(16), std::make_pair(4, 4));
  EXPECT_EQ(StratificationGrid(12), std::make_pair(4, 3));
  EXPECT_EQ(StratificationGrid(7), std::make_pair(7, 1));
}

TEST(Sampling, MultiJitteredIsUniformOnAverage) {
  // Mean of x over many patterns: 1/2 with standard error 1/sqrt(12 * count).
  double sum = 0;
  int count = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    Rng rng(SeedFor(3, "mj_mean", {static_cast<std::uint64_t>(trial)}));
    float xy[8];
    MultiJitteredSamples(4, rng, xy);
    for (int s = 0; s < 4; ++s) sum += xy[2 * s];
    count += 4;
  }
  EXPECT_NEAR(sum / count, 0.5, 5.0 / std::sqrt(12.0 * count));
}

TEST(Sampling, MultiJitteredShufflesAreUniform) {
  // N = 6: a 3 x 2 grid. Sample 0 (cell (0, 0)) has its x fine stratum drawn
  // from 2 choices (a power of two: bits) and its y fine stratum from 3 (the
  // multiply-and-reject path); each must be uniform (5 standard deviations).
  const int trials = 30000;
  int x_count[2] = {0, 0}, y_count[3] = {0, 0, 0};
  for (int t = 0; t < trials; ++t) {
    Rng rng(SeedFor(11, "mj_shuffle", {static_cast<std::uint64_t>(t)}));
    float xy[12];
    MultiJitteredSamples(6, rng, xy);
    ++x_count[static_cast<int>(xy[0] * 6) % 2];  // column 0 holds x strata 0 and 1
    ++y_count[static_cast<int>(xy[1] * 6) % 3];  // row 0 holds y strata 0, 1, 2
  }
  for (int c : x_count) EXPECT_NEAR(c, trials / 2.0, 5 * std::sqrt(trials * 0.25));
  for (int c : y_count) EXPECT_NEAR(c, trials / 3.0, 5 * std::sqrt(trials * (2.0 / 9.0)));
}

TEST(Sampling, SinCosPolynomialMatchesLibm) {
  double worst = 0;
  for (int i = -20000; i <= 20000; ++i) {
    const float u = static_cast<float>(i) / 7919.0f;
    float s, c;
    SinCos2Pi(u, &s, &c);
    const double a = 2.0 * std::numbers::pi * static_cast<double>(u);
    worst = std::max({worst, std::abs(s - std::sin(a)), std::abs(c - std::cos(a))});
  }
  EXPECT_LT(worst, 5e-7);
}

TEST(Sampling, ConeAndCosineSamplingHaveTheirMoments) {
  Rng rng(SeedFor(5, "cone"));
  const Eigen::Vector3f axis = Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized();
  Eigen::Vector3f t, b;
  OrthonormalBasis(axis, &t, &b);
  EXPECT_NEAR(t.dot(axis), 0.0f, 1e-6f);
  EXPECT_NEAR(b.dot(axis), 0.0f, 1e-6f);
  EXPECT_NEAR(t.dot(b), 0.0f, 1e-6f);
  EXPECT_NEAR(t.cross(b).dot(axis), 1.0f, 1e-6f);
  const float cos_max = std::cos(0.2f);
  const int n = 100000;
  double mean_cos = 0, mean_cosine_z = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f w = SampleCone(axis, t, b, cos_max, UniformFloat(rng), UniformFloat(rng));
    ASSERT_NEAR(w.norm(), 1.0f, 1e-5f);
    ASSERT_GE(w.dot(axis), cos_max - 1e-6f);
    mean_cos += w.dot(axis);
    const Eigen::Vector3f h = SampleCosineHemisphere(axis, t, b, UniformFloat(rng), UniformFloat(rng));
    ASSERT_GE(h.dot(axis), -1e-6f);
    mean_cosine_z += h.dot(axis);
  }
  // Uniform in the cone: E[cos] = (1 + cos_max)/2; cosine-weighted: E[cos] = 2/3.
  EXPECT_NEAR(mean_cos / n, (1 + cos_max) / 2, 5 * (1 - cos_max) / std::sqrt(12.0 * n));
  EXPECT_NEAR(mean_cosine_z / n, 2.0 / 3.0, 5 * std::sqrt(1.0 / 18) / std::sqrt(n));
}

TEST(Sampling, SrgbEncoderIsExactAgainstTheFormula) {
  const SrgbEncoder& enc = SharedSrgbEncoder();
  auto reference = [](double v) {
    v = std::clamp(v, 0.0, 1.0);
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    return static_cast<int>(std::floor(255.0 * s + 0.5));
  };
  Rng rng(SeedFor(1, "srgb"));
  for (int i = 0; i < 200000; ++i) {
    const float v = i < 65536 ? static_cast<float>(i) / 65536.0f : static_cast<float>(rng.Uniform(-0.1, 1.2));
    ASSERT_EQ(enc.Encode(v), reference(v)) << v;
    ASSERT_EQ(enc.Encode(v), enc.EncodeBySearch(v)) << v;
  }
  EXPECT_EQ(enc.Encode(std::nanf("")), 0);
  EXPECT_EQ(enc.Encode(-1.0f), 0);
  EXPECT_EQ(enc.Encode(7.0f), 255);
  EXPECT_EQ(enc.Encode(std::numeric_limits<float>::infinity()), 255);
  // Known values: sRGB(0.5) = 0.735357, sRGB(0.0031308) = 0.04045.
  EXPECT_NEAR(LinearToSrgb(0.5), 0.735357, 1e-6);
  EXPECT_NEAR(LinearToSrgb(0.0031308), 0.04045, 1e-6);
  for (double v = 0; v <= 1.0; v += 0.01) EXPECT_NEAR(SrgbToLinear(LinearToSrgb(v)), v, 1e-12);
}

TEST(Textures, CheckerStripesAndBands) {
  Material m;
  m.albedo = Eigen::Vector3d(0.1, 0.2, 0.3);
  m.texture.type = Texture::Type::kChecker;
  m.texture.scale = 0.1;
  m.texture.color_a = Eigen::Vector3d(1, 0, 0);
  m.texture.color_b = Eigen::Vector3d(0, 1, 0);
  const Eigen::AlignedBox3f box(Eigen::Vector3f(-1, -1, -1), Eigen::Vector3f(1, 1, 1));
  const MaterialSampler checker(m);
  // Cells are offset by kPatternOffset periods: the origin lies in cell (0,0,0): colour a.
  const float o = static_cast<float>(kPatternOffset);
  EXPECT_EQ(checker.Albedo({0, 0, 0}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(1, 0, 0));
  // One cell step along x (to the middle of the next cell) flips the colour; two restore it.
  const float step = 0.1f;
  EXPECT_EQ(checker.Albedo({step, 0, 0}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(checker.Albedo({2 * step, 0, 0}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(checker.Albedo({step, step, 0}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(1, 0, 0));
  // The cell boundary lies at (1 - o) periods.
  EXPECT_EQ(checker.Albedo({0.1f * (1 - o) - 1e-4f, 0, 0}, SurfacePart::kCurved, box, nullptr),
            Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(checker.Albedo({0.1f * (1 - o) + 1e-4f, 0, 0}, SurfacePart::kCurved, box, nullptr),
            Eigen::Vector3f(0, 1, 0));

  m.texture.type = Texture::Type::kStripes;
  m.texture.axis = Eigen::Vector3d(0, 2, 0);  // normalised internally
  const MaterialSampler stripes(m);
  EXPECT_EQ(stripes.Albedo({0.7f, 0.0f, 0.3f}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(stripes.Albedo({-0.2f, 0.1f, 0.9f}, SurfacePart::kCurved, box, nullptr),
            Eigen::Vector3f(0, 1, 0));

  m.texture.type = Texture::Type::kLabelBands;
  m.texture.band_low = 0.25;
  m.texture.band_high = 0.5;
  const MaterialSampler bands(m);
  // y from -1 to 1: the band is y in [-0.5, 0].
  EXPECT_EQ(bands.Albedo({0, -0.25f, 0}, SurfacePart::kCurved, box, nullptr), Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(bands.Albedo({0, 0.25f, 0}, SurfacePart::kCurved, box, nullptr), m.albedo.cast<float>());
  EXPECT_EQ(bands.Albedo({0, -0.75f, 0}, SurfacePart::kCurved, box, nullptr), m.albedo.cast<float>());
}

TEST(Textures, NoiseIsSeededBoundedAndSmooth) {
  const ValueNoise a(7), b(7), c(8);
  double differ = 0, max_jump = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3f p(0.013f * i, 0.7f - 0.007f * i, 0.37f * std::sin(0.01f * i));
    const float v = a.Fractal(p);
    ASSERT_GE(v, 0.0f);
    ASSERT_LE(v, 1.0f);
    ASSERT_EQ(v, b.Fractal(p));  // same seed, same value
    differ += std::abs(v - c.Fractal(p));
    max_jump = std::max(
        max_jump, static_cast<double>(std::abs(a.Octave(p) - a.Octave(p + Eigen::Vector3f(1e-4f, 0, 0)))));
  }
  EXPECT_GT(differ / 2000, 0.02);  // another seed, another pattern
  EXPECT_LT(max_jump, 1e-3);       // continuous
}

TEST(Textures, ImageLookupAndProjections) {
  ImageRgb img;
  img.width = 4;
  img.height = 2;
  for (int i = 0; i < 8; ++i) {
    img.rgb.push_back(static_cast<float>(i));
    img.rgb.push_back(0.0f);
    img.rgb.push_back(1.0f);
  }
  // Texel centres return the texel.
  for (int y = 0; y < 2; ++y) {
    for (int x = 0; x < 4; ++x) {
      EXPECT_FLOAT_EQ(SampleImage(img, (x + 0.5f) / 4, (y + 0.5f) / 2).x(), static_cast<float>(y * 4 + x));
    }
  }
  // Halfway between texels 0 and 1; u wraps (between 3 and 0); v clamps.
  EXPECT_FLOAT_EQ(SampleImage(img, 0.25f, 0.25f).x(), 0.5f);
  EXPECT_FLOAT_EQ(SampleImage(img, 1.0f, 0.25f).x(), 1.5f);
  EXPECT_FLOAT_EQ(SampleImage(img, 0.125f, -3.0f).x(), 0.0f);
  // Projections: the front of a cylinder (+z) maps to the image centre column.
  const Eigen::AlignedBox3f box(Eigen::Vector3f(-1, -2, -1), Eigen::Vector3f(1, 2, 1));
  const Eigen::Vector2f front = ImageUv(SurfacePart::kCurved, {0, 2, 1}, box, nullptr);
  EXPECT_FLOAT_EQ(front.x(), 0.5f);
  EXPECT_FLOAT_EQ(front.y(), 0.0f);                                                    // top row at the top
  EXPECT_FLOAT_EQ(ImageUv(SurfacePart::kCurved, {1, 0, 0}, box, nullptr).x(), 0.75f);  // +x to the right
  // Box front face upright: top-left corner is (0, 0).
  const Eigen::Vector2f tl = ImageUv(SurfacePart::kBoxPosZ, {-1, 2, 1}, box, nullptr);
  EXPECT_FLOAT_EQ(tl.x(), 0.0f);
  EXPECT_FLOAT_EQ(tl.y(), 0.0f);
  const Eigen::Vector2f uv(0.3f, 0.6f);
  EXPECT_EQ(ImageUv(SurfacePart::kMesh, {0, 0, 0}, box, &uv), uv);
}

TEST(Textures, UniformEnvironmentShIsExact) {
  Environment e;
  e.color = Eigen::Vector3d(0.3, 0.2, 0.1);
  const EnvironmentSampler env(e);
  for (const Eigen::Vector3f& n : {Eigen::Vector3f(0, 1, 0), Eigen::Vector3f(0.6f, 0, -0.8f)}) {
    const Eigen::Vector3f irr = env.Irradiance(n);
    EXPECT_NEAR(irr.x(), std::numbers::pi * 0.3, 1e-5);
    EXPECT_NEAR(irr.z(), std::numbers::pi * 0.1, 1e-5);
  }
  EXPECT_EQ(env.Radiance(Eigen::Vector3f(0, 0, 1)), e.color.cast<float>());
}

TEST(Textures, EnvironmentMapOrientation) {
  // A map that is bright only in its centre column (u = 1/2): the -z direction.
  auto map = std::make_shared<ImageRgb>();
  map->width = 8;
  map->height = 4;
  map->rgb.assign(3 * 8 * 4, 0.0f);
  for (int y = 0; y < 4; ++y) {
    for (int x : {3, 4}) map->rgb[3 * (y * 8 + x)] = 1.0f;
  }
  Environment e;
  e.type = Environment::Type::kMap;
  e.map = map;
  e.color = Eigen::Vector3d::Ones();
  const EnvironmentSampler env(e);
  EXPECT_NEAR(env.Radiance(Eigen::Vector3f(0, 0, -1)).x(), 1.0f, 1e-6);
  EXPECT_NEAR(env.Radiance(Eigen::Vector3f(0, 0, 1)).x(), 0.0f, 1e-6);
  // Turned by +90 degrees about +y (counter-clockwise from above), the bright
  // direction -z goes to -x.
  e.rotation_y = std::numbers::pi / 2;
  const EnvironmentSampler turned(e);
  EXPECT_NEAR(turned.Radiance(Eigen::Vector3f(-1, 0, 0)).x(), 1.0f, 1e-5);
  EXPECT_NEAR(turned.Radiance(Eigen::Vector3f(0, 0, -1)).x(), 0.0f, 1e-5);
}

}  // namespace
}  // namespace cpsim::sim
