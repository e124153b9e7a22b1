// Explicit, reproducible randomness (docs/reliability.md, "Determinism"; pbrt-v4 style).
//
// Every random draw comes from an Rng seeded by hashing (scene seed, frame index,
// purpose, id...). There is no global RNG and no clock seed. The generator and
// the distributions are implemented here (not <random>'s distributions, whose
// output is implementation-defined), so streams are identical across compilers.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string_view>

namespace cpsim {

// 64-bit mix (splitmix64 finaliser). Inline: per-pixel seeding in the
// renderer's inner loop calls it.
inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
// Stable 64-bit hash of a string (FNV-1a then Mix64).
std::uint64_t HashString(std::string_view s);
// Seed for one purpose: hash of (seed, purpose, ids...). Equal inputs give
// equal seeds on every machine; changing any input decorrelates the stream.
std::uint64_t SeedFor(std::uint64_t seed, std::string_view purpose,
                      std::initializer_list<std::uint64_t> ids = {});

// PCG32 (O'Neill, "PCG: A Family of Simple Fast Space-Efficient Statistically
// Good Algorithms for Random Number Generation", 2014), 64-bit state. Seeding
// and NextU32 are inline (the renderer seeds and draws per pixel and lane).
class Rng {
 public:
  explicit Rng(std::uint64_t seed, std::uint64_t stream = 0x853c49e6748fea9bULL)
      : Rng(RawTag{}, Mix64(seed), stream) {}
  // The reference generator's own seeding, pcg32_srandom_r(initstate, initseq)
  // (the constructor above feeds it Mix64(seed)); for testing against pcg32-demo.
  static Rng FromPcgState(std::uint64_t initstate, std::uint64_t initseq);

  std::uint32_t NextU32() {
    const std::uint64_t old = state_;
    state_ = old * 6364136223846793005ULL + inc_;
    const auto xorshifted = static_cast<std::uint32_t>(((old >> 18u) ^ old) >> 27u);
    const auto rot = static_cast<std::uint32_t>(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31u));
  }
  // Uniform in [0, 1) with 53 random bits (two 32-bit draws).
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0 (unbiased, Lemire's method with rejection).
  std::uint32_t UniformInt(std::uint32_t n);
  // Standard normal (Box-Muller; the second value is cached).
  double Normal();
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }
  // True with probability p.
  bool Bernoulli(double p) { return Uniform() < p; }

 private:
  struct RawTag {};
  // pcg32_srandom_r: state 0, one step, += initstate, one step.
  Rng(RawTag, std::uint64_t initstate, std::uint64_t initseq) : state_(0), inc_((initseq << 1u) | 1u) {
    NextU32();
    state_ += initstate;
    NextU32();
  }
  std::uint64_t state_;
  std::uint64_t inc_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace cpsim
