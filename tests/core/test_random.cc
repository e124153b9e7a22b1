#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pipeline/core/random.h"

namespace cpsim {
namespace {

TEST(Random, SameSeedSameStream) {
  Rng a(SeedFor(7, "camera", {3}));
  Rng b(SeedFor(7, "camera", {3}));
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.NextU32(), b.NextU32());
}

TEST(Random, PurposeAndIdsDecorrelate) {
  EXPECT_NE(SeedFor(7, "camera", {3}), SeedFor(7, "light", {3}));
  EXPECT_NE(SeedFor(7, "camera", {3}), SeedFor(7, "camera", {4}));
  EXPECT_NE(SeedFor(7, "camera", {3}), SeedFor(8, "camera", {3}));
  EXPECT_NE(SeedFor(7, "camera", {3, 1}), SeedFor(7, "camera", {1, 3}));
}

TEST(Random, MatchesPcg32Reference) {
  // First outputs of O'Neill's pcg32-demo (pcg32_srandom_r(&rng, 42u, 54u)).
  Rng rng = Rng::FromPcgState(42u, 54u);
  const std::uint32_t expected[] = {0xa15c02b7u, 0x7b47f409u, 0xba1d3330u,
                                    0x83d2f293u, 0xbfa4784bu, 0xcbed606eu};
  for (std::uint32_t e : expected) EXPECT_EQ(rng.NextU32(), e);
}

TEST(Random, UniformMomentsAndRange) {
  Rng rng(1);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  // Mean 1/2 (sd of the mean 0.29/sqrt(n) = 6.5e-4), variance 1/12.
  EXPECT_NEAR(sum / n, 0.5, 0.004);
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), 1.0 / 12.0, 0.002);
}

TEST(Random, NormalMoments) {
  Rng rng(2);
  const int n = 200000;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.02);
}

TEST(Random, UniformIntCoversRangeEvenly) {
  Rng rng(3);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) {
    const auto v = rng.UniformInt(7);
    ASSERT_LT(v, 7u);
    ++counts[v];
  }
  for (int c : counts) EXPECT_NEAR(c, n / 7, 400);  // sd ~ 92
}

}  // namespace
}  // namespace cpsim
