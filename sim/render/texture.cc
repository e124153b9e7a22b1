#include "sim/render/texture.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pipeline/core/random.h"
#include "sim/render/sampling.h"

namespace cpsim::sim {
namespace {

constexpr float kPiF = std::numbers::pi_v<float>;

float Fraction(float x, float lo, float hi) { return hi > lo ? (x - lo) / (hi - lo) : 0.5f; }

// floor(x) as an integer, inline (SSE2 has no rounding instruction, and the
// libm call dominates a texture lookup). Exact for |x| < 2^62.
inline long long FloorInt(double x) {
  const long long i = static_cast<long long>(x);
  return i - (static_cast<double>(i) > x ? 1 : 0);
}
inline int FloorInt(float x) {
  const int i = static_cast<int>(x);
  return i - (static_cast<float>(i) > x ? 1 : 0);
}
// floor(x) of a float as a 64-bit integer (exact for |x| < 2^62).
inline long long FloorInt64(float x) {
  const long long i = static_cast<long long>(x);
  return i - (static_cast<float>(i) > x ? 1 : 0);
}

// Pattern cell indices: |x| stays below 1e10 (coordinates <= 1e4 m, scale >=
// 1e-6 m; ValidateSceneInstance), far inside FloorInt's exact range.

float Smooth(float t) { return t * t * (3.0f - 2.0f * t); }

}  // namespace

ValueNoise::ValueNoise(std::uint64_t seed) {
  Rng rng(SeedFor(seed, "texture_noise"));
  for (int i = 0; i < 256; ++i) values_[i] = UniformFloat(rng);
  for (int i = 0; i < 256; ++i) perm_[i] = static_cast<std::uint8_t>(i);
  for (int i = 255; i > 0; --i) {
    const int j = static_cast<int>(rng.UniformInt(static_cast<std::uint32_t>(i + 1)));
    std::swap(perm_[i], perm_[j]);
  }
  for (int i = 0; i < 256; ++i) perm_[256 + i] = perm_[i];
}

// In float throughout, bit for bit the former double formulation without its
// conversions: floor(x) of a float x is exactly representable as a float
// (below 2^23 in magnitude it is a small integer, above it x is already an
// integer), and x - floor(x) in float is the exact difference rounded once, as
// the double subtraction (exact, or so close to 1 that both round to the same
// float) rounded to float was.
float ValueNoise::Octave(const Eigen::Vector3f& p) const {
  const long long fx = FloorInt64(p.x());
  const long long fy = FloorInt64(p.y());
  const long long fz = FloorInt64(p.z());
  const float tx = Smooth(p.x() - static_cast<float>(fx));
  const float ty = Smooth(p.y() - static_cast<float>(fy));
  const float tz = Smooth(p.z() - static_cast<float>(fz));
  const int ix = static_cast<int>(fx & 255);
  const int iy = static_cast<int>(fy & 255);
  const int iz = static_cast<int>(fz & 255);
  // The lattice hash perm[perm[perm[x] + y] + z] of the 8 corners, each level
  // loaded once.
  const int a0 = perm_[ix], a1 = perm_[ix + 1];
  const int iy1 = (iy + 1) & 255, iz1 = (iz + 1) & 255;
  const int b00 = perm_[a0 + iy], b01 = perm_[a0 + iy1], b10 = perm_[a1 + iy], b11 = perm_[a1 + iy1];
  const float v000 = values_[perm_[b00 + iz]], v001 = values_[perm_[b00 + iz1]];
  const float v010 = values_[perm_[b01 + iz]], v011 = values_[perm_[b01 + iz1]];
  const float v100 = values_[perm_[b10 + iz]], v101 = values_[perm_[b10 + iz1]];
  const float v110 = values_[perm_[b11 + iz]], v111 = values_[perm_[b11 + iz1]];
  const float x00 = v000 + tx * (v100 - v000);
  const float x10 = v010 + tx * (v110 - v010);
  const float x01 = v001 + tx * (v101 - v001);
  const float x11 = v011 + tx * (v111 - v011);
  const float y0 = x00 + ty * (x10 - x00);
  const float y1 = x01 + ty * (x11 - x01);
  return y0 + tz * (y1 - y0);
}

float ValueNoise::Fractal(const Eigen::Vector3f& p) const {
  float sum = 0.0f, amplitude = 1.0f, norm = 0.0f;
  Eigen::Vector3f q = p;
  for (int o = 0; o < 4; ++o) {
    sum += amplitude * Octave(q);
    norm += amplitude;
    amplitude *= 0.5f;
    q = 2.0f * q + Eigen::Vector3f(17.31f, 5.77f, 11.13f);  // decorrelate octaves
  }
  return std::clamp(sum / norm, 0.0f, 1.0f);
}

Eigen::Vector2f ImageUv(SurfacePart part, const Eigen::Vector3f& p, const Eigen::AlignedBox3f& b,
                        const Eigen::Vector2f* mesh_uv) {
  const Eigen::Vector3f& lo = b.min();
  const Eigen::Vector3f& hi = b.max();
  const float fx = Fraction(p.x(), lo.x(), hi.x());
  const float fy = Fraction(p.y(), lo.y(), hi.y());
  const float fz = Fraction(p.z(), lo.z(), hi.z());
  switch (part) {
    case SurfacePart::kCurved:
      return {0.5f + std::atan2(p.x(), p.z()) / (2.0f * kPiF), 1.0f - fy};
    case SurfacePart::kCapTop:
      return {fx, fz};
    case SurfacePart::kCapBottom:
      return {fx, 1.0f - fz};
    case SurfacePart::kBoxPosX:
      return {1.0f - fz, 1.0f - fy};
    case SurfacePart::kBoxNegX:
      return {fz, 1.0f - fy};
    case SurfacePart::kBoxPosY:
      return {fx, fz};
    case SurfacePart::kBoxNegY:
      return {fx, 1.0f - fz};
    case SurfacePart::kBoxPosZ:
      return {fx, 1.0f - fy};
    case SurfacePart::kBoxNegZ:
      return {1.0f - fx, 1.0f - fy};
    case SurfacePart::kMesh:
      if (mesh_uv != nullptr) return *mesh_uv;
      return {fx, fz};
  }
  return {fx, fz};
}

Eigen::Vector3f SampleImage(const ImageRgb& image, float u, float v) {
  const int w = image.width;
  const int h = image.height;
  // Texture coordinates are bounded (|uv| <= 1e6, ValidateSceneInstance), so
  // the integer conversions below cannot overflow.
  const float x = (u - static_cast<float>(FloorInt(u))) * static_cast<float>(w) - 0.5f;
  const float y = std::clamp(v, 0.0f, 1.0f) * static_cast<float>(h) - 0.5f;
  const int xi = FloorInt(x);
  const int yi = FloorInt(y);
  const float ax = x - static_cast<float>(xi);
  const float ay = y - static_cast<float>(yi);
  int x0 = xi;
  int x1 = x0 + 1;
  x0 = (x0 % w + w) % w;
  x1 = (x1 % w + w) % w;
  const int y0 = std::clamp(yi, 0, h - 1);
  const int y1 = std::clamp(yi + 1, 0, h - 1);
  auto texel = [&](int xx, int yy) {
    const float* t = image.rgb.data() + 3 * (static_cast<size_t>(yy) * w + xx);
    return Eigen::Vector3f(t[0], t[1], t[2]);
  };
  const Eigen::Vector3f top = (1.0f - ax) * texel(x0, y0) + ax * texel(x1, y0);
  const Eigen::Vector3f bottom = (1.0f - ax) * texel(x0, y1) + ax * texel(x1, y1);
  return (1.0f - ay) * top + ay * bottom;
}

MaterialSampler::MaterialSampler(const Material& material)
    : material_(material),
      albedo_(material.albedo.cast<float>()),
      colors_{material.texture.color_a.cast<float>(), material.texture.color_b.cast<float>()},
      axis_(material.texture.axis.normalized().cast<float>()),
      inv_scale_(static_cast<float>(1.0 / material.texture.scale)),
      specular_(static_cast<float>(material.specular)),
      shininess_(static_cast<float>(material.shininess)),
      specular_cutoff_(material.shininess > 0.0 ? static_cast<float>(std::pow(1e-6, 1.0 / material.shininess))
                                                : 0.0f),
      noise_(material.texture.noise_seed) {}

Eigen::Vector3f MaterialSampler::Albedo(const Eigen::Vector3f& p, SurfacePart part,
                                        const Eigen::AlignedBox3f& bounds,
                                        const Eigen::Vector2f* mesh_uv) const {
  const Texture& t = material_.texture;
  const double o = kPatternOffset;
  switch (t.type) {
    case Texture::Type::kNone:
      return albedo_;
    case Texture::Type::kChecker: {
      const double s = inv_scale_;
      const long long parity = FloorInt(p.x() * s + o) + FloorInt(p.y() * s + o) + FloorInt(p.z() * s + o);
      return colors_[parity & 1];  // indexed, not branched: the cells alternate unpredictably
    }
    case Texture::Type::kStripes:
      return colors_[FloorInt(static_cast<double>(p.dot(axis_)) * inv_scale_ + o) & 1];
    case Texture::Type::kNoise: {
      const float f = noise_.Fractal(p * inv_scale_);
      return colors_[0] + f * (colors_[1] - colors_[0]);
    }
    case Texture::Type::kLabelBands: {
      const Eigen::Vector3f c = bounds.center();
      const Eigen::Vector3f e = 0.5f * bounds.sizes();
      const float mid = c.dot(axis_);
      const float half = e.dot(axis_.cwiseAbs());
      const float f = half > 0 ? (p.dot(axis_) - (mid - half)) / (2.0f * half) : 0.5f;
      return (f >= static_cast<float>(t.band_low) && f <= static_cast<float>(t.band_high)) ? colors_[0]
                                                                                           : albedo_;
    }
    case Texture::Type::kImage: {
      const Eigen::Vector2f uv = ImageUv(part, p, bounds, mesh_uv);
      return SampleImage(*t.image, uv.x(), uv.y());
    }
  }
  return albedo_;
}

EnvironmentSampler::EnvironmentSampler(const Environment& environment)
    : env_(environment),
      color_(environment.color.cast<float>()),
      cos_rot_(static_cast<float>(std::cos(environment.rotation_y))),
      sin_rot_(static_cast<float>(std::sin(environment.rotation_y))) {
  for (auto& c : sh_) c.setZero();
  if (env_.type == Environment::Type::kUniform || !env_.map) {
    // Only L_00 is non-zero: integral of L Y_00 over the sphere = L sqrt(4 pi).
    sh_[0] = color_ * static_cast<float>(std::sqrt(4.0 * std::numbers::pi));
    return;
  }
  // Project on a grid of at most 256 x 128 cells (the map's own texels when
  // smaller), with exact cell solid angles.
  const int gw = std::min(env_.map->width, 256);
  const int gh = std::min(env_.map->height, 128);
  const double pi = std::numbers::pi;
  std::array<Eigen::Vector3d, 9> acc;
  for (auto& a : acc) a.setZero();
  for (int j = 0; j < gh; ++j) {
    const double th0 = pi * j / gh, th1 = pi * (j + 1) / gh, th = pi * (j + 0.5) / gh;
    const double d_omega = (2.0 * pi / gw) * (std::cos(th0) - std::cos(th1));
    for (int i = 0; i < gw; ++i) {
      const double phi = ((i + 0.5) / gw - 0.5) * 2.0 * pi;
      // Map-frame direction, then into the world by +rotation_y about y.
      const double mx = std::sin(th) * std::sin(phi), my = std::cos(th), mz = -std::sin(th) * std::cos(phi);
      const double c = cos_rot_, s = sin_rot_;
      const double x = c * mx + s * mz, y = my, z = -s * mx + c * mz;
      const Eigen::Vector3d l =
          SampleImage(*env_.map, static_cast<float>((i + 0.5) / gw), static_cast<float>((j + 0.5) / gh))
              .cast<double>()
              .cwiseProduct(env_.color) *
          d_omega;
      const double y_lm[9] = {0.282095,
                              0.488603 * y,
                              0.488603 * z,
                              0.488603 * x,
                              1.092548 * x * y,
                              1.092548 * y * z,
                              0.315392 * (3 * z * z - 1),
                              1.092548 * x * z,
                              0.546274 * (x * x - y * y)};
      for (int k = 0; k < 9; ++k) acc[k] += y_lm[k] * l;
    }
  }
  for (int k = 0; k < 9; ++k) sh_[k] = acc[k].cast<float>();
}

Eigen::Vector3f EnvironmentSampler::Radiance(const Eigen::Vector3f& d) const {
  if (env_.type == Environment::Type::kUniform || !env_.map) return color_;
  // World -> map frame: rotate by -rotation_y about +y.
  const float mx = cos_rot_ * d.x() - sin_rot_ * d.z();
  const float mz = sin_rot_ * d.x() + cos_rot_ * d.z();
  const float u = 0.5f + std::atan2(mx, -mz) / (2.0f * kPiF);
  const float v = std::acos(std::clamp(d.y(), -1.0f, 1.0f)) / kPiF;
  return SampleImage(*env_.map, u, v).cwiseProduct(color_);
}

Eigen::Vector3f EnvironmentSampler::Irradiance(const Eigen::Vector3f& n) const {
  const float x = n.x(), y = n.y(), z = n.z();
  constexpr float a0 = kPiF, a1 = 2.0f * kPiF / 3.0f, a2 = kPiF / 4.0f;
  Eigen::Vector3f e = a0 * 0.282095f * sh_[0] + a1 * 0.488603f * (y * sh_[1] + z * sh_[2] + x * sh_[3]) +
                      a2 * (1.092548f * (x * y * sh_[4] + y * z * sh_[5] + x * z * sh_[7]) +
                            0.315392f * (3 * z * z - 1) * sh_[6] + 0.546274f * (x * x - y * y) * sh_[8]);
  return e.cwiseMax(0.0f);
}

}  // namespace cpsim::sim
