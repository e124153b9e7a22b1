#include "sim/render/sampling.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "pipeline/core/error.h"

namespace cpsim::sim {

std::pair<int, int> StratificationGrid(int n) {
  CPSIM_CHECK(n >= 1, "StratificationGrid needs n >= 1");
  int rows = static_cast<int>(std::floor(std::sqrt(static_cast<double>(n))));
  while (rows > 1 && n % rows != 0) --rows;
  return {n / rows, rows};
}

void MultiJitteredSamples(int n, Rng& rng, float* xy) {
  MultiJitteredSamples(n, StratificationGrid(n), rng, xy);
}

namespace {

// 16-bit chunks of Rng draws, for the small integers of the shuffles: one
// draw serves two chunks (or up to 32 one-bit decisions when n is a power of two).
class BitPool {
 public:
  explicit BitPool(Rng& rng) : rng_(rng) {}
  std::uint32_t Take(int bits) {
    if (left_ < bits) {
      pool_ = rng_.NextU32();
      left_ = 32;
    }
    const std::uint32_t v = pool_ & ((1u << bits) - 1u);
    pool_ >>= bits;
    left_ -= bits;
    return v;
  }
  // Uniform integer in [0, n), n in [1, 65536]: exact (bit extraction for
  // powers of two, Lemire's multiply-and-reject on 16-bit chunks otherwise).
  std::uint32_t Below(std::uint32_t n) {
    if ((n & (n - 1)) == 0) return n == 1 ? 0 : Take(std::countr_zero(n));
    std::uint32_t m = Take(16) * n;
    std::uint32_t low = m & 0xFFFFu;
    if (low < n) {
      const std::uint32_t threshold = (65536u - n) % n;
      while (low < threshold) {
        m = Take(16) * n;
        low = m & 0xFFFFu;
      }
    }
    return m >> 16;
  }

 private:
  Rng& rng_;
  std::uint32_t pool_ = 0;
  int left_ = 0;
};

}  // namespace

void MultiJitteredSamples(int n, std::pair<int, int> grid, Rng& rng, float* xy) {
  const auto [m, k] = grid;  // m columns (x), k rows (y)
  const float inv_n = 1.0f / static_cast<float>(n);
  // Canonical arrangement: sample (i, j) in cell (i, j); its x fine stratum is
  // j within column i, its y fine stratum i within row j.
  // The two jitters of a sample come from the two 16-bit halves of one draw
  // (a 1/65536 step within a stratum of 1/n pixel).
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < m; ++i) {
      const int s = j * m + i;
      const std::uint32_t bits = rng.NextU32();
      const float jx = static_cast<float>(bits >> 16) * (1.0f / 65536.0f);
      const float jy = static_cast<float>(bits & 0xFFFFu) * (1.0f / 65536.0f);
      xy[2 * s] = (static_cast<float>(i * k + j) + jx) * inv_n;
      xy[2 * s + 1] = (static_cast<float>(j * m + i) + jy) * inv_n;
    }
  }
  // Shuffle the x fine strata within each column, the y fine strata within each
  // row (Fisher-Yates; n <= 4096 keeps every range below 2^16).
  BitPool pool(rng);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < k - 1; ++j) {
      const int r = j + static_cast<int>(pool.Below(static_cast<std::uint32_t>(k - j)));
      std::swap(xy[2 * (j * m + i)], xy[2 * (r * m + i)]);
    }
  }
  for (int j = 0; j < k; ++j) {
    for (int i = 0; i < m - 1; ++i) {
      const int r = i + static_cast<int>(pool.Below(static_cast<std::uint32_t>(m - i)));
      std::swap(xy[2 * (j * m + i) + 1], xy[2 * (j * m + r) + 1]);
    }
  }
  // Rounding may reach 1.0f at the top of the last stratum (large n): clamp.
  for (int s = 0; s < 2 * n; ++s) xy[s] = std::min(xy[s], 0x1.fffffep-1f);
}

void OrthonormalBasis(const Eigen::Vector3f& n, Eigen::Vector3f* t, Eigen::Vector3f* b) {
  const float sign = std::copysign(1.0f, n.z());
  const float a = -1.0f / (sign + n.z());
  const float c = n.x() * n.y() * a;
  *t = Eigen::Vector3f(1.0f + sign * n.x() * n.x() * a, sign * c, -sign * n.x());
  *b = Eigen::Vector3f(c, sign + n.y() * n.y() * a, -n.y());
}

Eigen::Vector3f SampleCone(const Eigen::Vector3f& axis, const Eigen::Vector3f& t, const Eigen::Vector3f& b,
                           float cos_max, float u1, float u2) {
  const float cos_theta = 1.0f - u1 * (1.0f - cos_max);
  const float sin_theta = std::sqrt(std::max(0.0f, 1.0f - cos_theta * cos_theta));
  float sp, cp;
  SinCos2Pi(u2, &sp, &cp);
  return t * (sin_theta * cp) + b * (sin_theta * sp) + axis * cos_theta;
}

Eigen::Vector3f SampleCosineHemisphere(const Eigen::Vector3f& n, const Eigen::Vector3f& t,
                                       const Eigen::Vector3f& b, float u1, float u2) {
  const float r = std::sqrt(u1);
  float sp, cp;
  SinCos2Pi(u2, &sp, &cp);
  const float z = std::sqrt(std::max(0.0f, 1.0f - u1));
  return t * (r * cp) + b * (r * sp) + n * z;
}

double LinearToSrgb(double v) {
  v = std::clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

double SrgbToLinear(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
}

SrgbEncoder::SrgbEncoder() {
  thresholds_[0] = 0.0f;
  for (int k = 1; k < 256; ++k) {
    // Smallest float v with round(255 * LinearToSrgb(v)) >= k, found by
    // bisection on the float grid so that Encode agrees with the double formula.
    const double target = (k - 0.5) / 255.0;
    float lo = 0.0f, hi = 1.0f;
    for (int it = 0; it < 64; ++it) {
      const float mid = 0.5f * (lo + hi);
      if (mid == lo || mid == hi) break;
      if (LinearToSrgb(mid) >= target)
        hi = mid;
      else
        lo = mid;
    }
    thresholds_[k] = hi;
  }
  lut_.resize(65536);
  for (int b = 0; b < 65536; ++b) lut_[b] = EncodeBySearch(static_cast<float>(b) / 65536.0f);
}

const SrgbEncoder& SharedSrgbEncoder() {
  static const SrgbEncoder encoder;
  return encoder;
}

std::uint8_t SrgbEncoder::EncodeBySearch(float v) const {
  if (!(v > 0.0f)) return 0;  // also NaN
  // Number of thresholds k in [1, 255] with thresholds_[k] <= v.
  const float* end = thresholds_ + 256;
  const float* it = std::upper_bound(thresholds_ + 1, end, v);
  return static_cast<std::uint8_t>(it - (thresholds_ + 1));
}

}  // namespace cpsim::sim
