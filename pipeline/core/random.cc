#include "pipeline/core/random.h"

#include <cmath>
#include <numbers>

#include "pipeline/core/error.h"

namespace cpsim {

std::uint64_t HashString(std::string_view s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return Mix64(h);
}

std::uint64_t SeedFor(std::uint64_t seed, std::string_view purpose,
                      std::initializer_list<std::uint64_t> ids) {
  std::uint64_t h = Mix64(seed ^ 0x6a09e667f3bcc909ULL);
  h = Mix64(h ^ HashString(purpose));
  for (std::uint64_t id : ids) h = Mix64(h ^ Mix64(id + 0x3c6ef372fe94f82bULL));
  return h;
}

Rng Rng::FromPcgState(std::uint64_t initstate, std::uint64_t initseq) {
  return Rng(RawTag{}, initstate, initseq);
}

double Rng::Uniform() {
  const std::uint64_t hi = NextU32() >> 5;                                   // 27 bits
  const std::uint64_t lo = NextU32() >> 6;                                   // 26 bits
  return static_cast<double>((hi << 26) | lo) * (1.0 / 9007199254740992.0);  // / 2^53
}

std::uint32_t Rng::UniformInt(std::uint32_t n) {
  CPSIM_CHECK(n > 0, "UniformInt(0)");
  std::uint64_t m = static_cast<std::uint64_t>(NextU32()) * n;
  auto low = static_cast<std::uint32_t>(m);
  if (low < n) {
    const std::uint32_t threshold = (-n) % n;
    while (low < threshold) {
      m = static_cast<std::uint64_t>(NextU32()) * n;
      low = static_cast<std::uint32_t>(m);
    }
  }
  return static_cast<std::uint32_t>(m >> 32);
}

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double theta = 2.0 * std::numbers::pi * u2;
  spare_ = r * std::sin(theta);
  has_spare_ = true;
  return r * std::cos(theta);
}

}  // namespace cpsim
