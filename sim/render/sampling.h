// Sampling primitives of the renderer (docs/rendering.md, "Anti-aliasing",
// "Lights"). Every random number comes from a cpsim::Rng the caller seeds with
// SeedFor(...); nothing here keeps state.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pipeline/core/random.h"

namespace cpsim::sim {

// Uniform float in [0, 1) with 24 random bits (one Rng draw).
inline float UniformFloat(Rng& rng) { return static_cast<float>(rng.NextU32() >> 8) * (1.0f / 16777216.0f); }

// Two uniform floats in [0, 1) from the 16-bit halves of one Rng draw (light
// and environment samples: a 1/65536 grid is far finer than the estimator's noise).
inline void UniformPair(Rng& rng, float* u1, float* u2) {
  const std::uint32_t bits = rng.NextU32();
  *u1 = static_cast<float>(bits >> 16) * (1.0f / 65536.0f);
  *u2 = static_cast<float>(bits & 0xFFFFu) * (1.0f / 65536.0f);
}

// sin and cos of 2 pi u for |u| < 2^31, by folding to [-1/4, 1/4] turn and
// a degree-11 odd Taylor polynomial (absolute error < 1e-7, pure float
// arithmetic: identical results on every machine, vectorisable).
inline void SinCos2Pi(float u, float* s, float* c) {
  auto sin_turns = [](float x) {  // sin(2 pi x), x in [-1/2, 1/2]
    x = x > 0.25f ? 0.5f - x : x;
    x = x < -0.25f ? -0.5f - x : x;
    const float a = 6.28318530717958647692f * x;
    const float a2 = a * a;
    return a * (1.0f +
                a2 * (-1.0f / 6 + a2 * (1.0f / 120 + a2 * (-1.0f / 5040 +
                                                           a2 * (1.0f / 362880 + a2 * (-1.0f / 39916800))))));
  };
  const float x = u - static_cast<float>(static_cast<int>(u + (u >= 0 ? 0.5f : -0.5f)));  // u - round(u)
  float y = x + 0.25f;  // cos = sin(+1/4 turn)
  y = y > 0.5f ? y - 1.0f : y;
  *s = sin_turns(x);
  *c = sin_turns(y);
}

// Stratification grid for n samples: (columns, rows) with columns * rows = n
// and rows the largest divisor of n not above sqrt(n) (k x k when n = k^2).
std::pair<int, int> StratificationGrid(int n);

// n multi-jittered sample positions in [0, 1)^2 (Chiu, Shirley and Wang,
// "Multi-jittered sampling", Graphics Gems IV, 1994; the shuffle of Kensler,
// "Correlated Multi-Jittered Sampling", Pixar TM 13-01, 2013, listing 1).
// With (columns, rows) = StratificationGrid(n), the set is stratified three
// ways at once: one sample in each of the columns x rows cells, one in each of
// the n vertical strips of width 1/n and one in each of the n horizontal strips
// of height 1/n. Hence the coverage estimate of a pixel cut by an axis-aligned
// edge is within 1/n of the true coverage, and for any straight edge within
// (columns + rows - 1)/n. Writes xy[2 s], xy[2 s + 1] for s in [0, n); sample
// s lies in cell (s % columns, s / columns). n in [1, 4096]. The two jitters of
// a sample are the 16-bit halves of one draw; the shuffles draw exact uniform
// integers from further 16-bit chunks (bits for power-of-two ranges).
void MultiJitteredSamples(int n, Rng& rng, float* xy);
// The same with the grid precomputed: grid = StratificationGrid(n).
void MultiJitteredSamples(int n, std::pair<int, int> grid, Rng& rng, float* xy);

// Orthonormal basis (t, b) completing the unit vector n to a right-handed
// frame (t, b, n) (Duff et al., "Building an Orthonormal Basis, Revisited",
// JCGT 2017).
void OrthonormalBasis(const Eigen::Vector3f& n, Eigen::Vector3f* t, Eigen::Vector3f* b);

// Direction uniformly distributed (in solid angle) in the cone of half-angle
// acos(cos_max) about the unit `axis`; (t, b) from OrthonormalBasis(axis).
// u1, u2 uniform in [0, 1). Unit length to float rounding.
Eigen::Vector3f SampleCone(const Eigen::Vector3f& axis, const Eigen::Vector3f& t, const Eigen::Vector3f& b,
                           float cos_max, float u1, float u2);

// Cosine-distributed direction (pdf cos(theta)/pi) in the hemisphere about the
// unit `n` (Malley's method: a uniform disc point lifted to the hemisphere).
Eigen::Vector3f SampleCosineHemisphere(const Eigen::Vector3f& n, const Eigen::Vector3f& t,
                                       const Eigen::Vector3f& b, float u1, float u2);

// The sRGB transfer function (IEC 61966-2-1) and its inverse, on [0, 1].
double LinearToSrgb(double linear);
double SrgbToLinear(double srgb);

// Exact 8-bit sRGB encoding of a linear value:
//   code = round(255 * LinearToSrgb(clamp(v, 0, 1))), halves rounded up,
// without a pow per pixel: a 65536-bucket table gives the code at the start of
// the bucket and the linear thresholds between codes finish the job (at most
// one step, the transfer curve never rises by a full code within a bucket).
// NaN encodes as 0. Immutable once built; use SharedSrgbEncoder().
class SrgbEncoder {
 public:
  SrgbEncoder();
  std::uint8_t Encode(float linear) const {
    if (!(linear > 0.0f)) return 0;  // also NaN
    if (linear >= 1.0f) return 255;
    int code = lut_[static_cast<int>(linear * 65536.0f)];
    while (code < 255 && linear >= thresholds_[code + 1]) ++code;
    return static_cast<std::uint8_t>(code);
  }
  // The same by binary search over the thresholds alone (the reference for tests).
  std::uint8_t EncodeBySearch(float linear) const;

 private:
  float thresholds_[256];          // thresholds_[k]: smallest float whose code is >= k (k >= 1); [0] = 0
  std::vector<std::uint8_t> lut_;  // code of bucket start b / 65536
};

// The process-wide encoder (built once, thread-safe, immutable).
const SrgbEncoder& SharedSrgbEncoder();

}  // namespace cpsim::sim
