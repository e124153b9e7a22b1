// AP integration (pipeline/eval/ap.h) on hand-computed sequences.
#include <gtest/gtest.h>

#include "pipeline/eval/ap.h"

namespace cpsim {
namespace {

TEST(VocAveragePrecision, HandComputed) {
  // recall [0.5, 0.5], precision [1, 0.5]: padded r [0, .5, .5, 1], p [0, 1, .5, 0],
  // monotone [1, 1, .5, 0]; recall changes at 1 (+0.5 x 1) and 3 (+0.5 x 0): 0.5.
  EXPECT_DOUBLE_EQ(VocAveragePrecision({0.5, 0.5}, {1.0, 0.5}), 0.5);
  // recall [0, 0.5], precision [0, 0.5]: monotone [.5, .5, .5, 0]: 0.5 x 0.5 = 0.25.
  EXPECT_DOUBLE_EQ(VocAveragePrecision({0.0, 0.5}, {0.0, 0.5}), 0.25);
  // Empty sequence: r [0, 1], p [0, 0]: 0.
  EXPECT_DOUBLE_EQ(VocAveragePrecision({}, {}), 0.0);
}

TEST(RankedAveragePrecision, SortedHitsWithPaddingAndMonotonePrecision) {
  // G = 3, hits in rank order [1, 0, 1, 0, 1]:
  //   recall    [1/3, 1/3, 2/3, 2/3, 1]
  //   precision [1, 1/2, 2/3, 1/2, 3/5]
  //   monotone (from the right, padded with 0): [1, 1, 2/3, 2/3, 3/5, 3/5, 0] after the leading pad
  //   AP = 1/3 x 1 + 1/3 x 2/3 + 1/3 x 3/5 = 34/45.
  EXPECT_NEAR(RankedAveragePrecision({1, 0, 1, 0, 1}, 3.0), 34.0 / 45.0, 1e-15);
  // Monotone precision matters: a late hit lifts earlier precision.
  // [0, 1], G = 1: recall [0, 1], precision [0, 1/2] -> 1 x 1/2.
  EXPECT_DOUBLE_EQ(RankedAveragePrecision({0, 1}, 1.0), 0.5);
  // All hits but half the GT found: AP = max recall = 0.5.
  EXPECT_DOUBLE_EQ(RankedAveragePrecision({1, 1}, 4.0), 0.5);
  // Nothing predicted: 0.
  EXPECT_DOUBLE_EQ(RankedAveragePrecision({}, 2.0), 0.0);
  // Only misses: 0.
  EXPECT_DOUBLE_EQ(RankedAveragePrecision({0, 0, 0}, 2.0), 0.0);
  // Duplicates counted as hits push recall past 1: [1, 1] with G = 1 gives recall
  // [1, 2]; padding appends recall 1 (a step of -1 at precision 0): AP = 2. This is
  // the reference formula under non-one-to-one matching (the strict protocol avoids it).
  EXPECT_DOUBLE_EQ(RankedAveragePrecision({1, 1}, 1.0), 2.0);
}

TEST(FrameOrderAveragePrecision, DependsOnFrameOrder) {
  // docs/reference.md#ap: one frame with a hit and one with a miss, one GT each (G = 2).
  EXPECT_DOUBLE_EQ(FrameOrderAveragePrecision({{1, 0}, {0, 1}}, 2.0), 0.50);
  EXPECT_DOUBLE_EQ(FrameOrderAveragePrecision({{0, 1}, {1, 0}}, 2.0), 0.25);
  // A frame with no predictions first: tp + fp = 0 -> precision 0, no recall change.
  EXPECT_DOUBLE_EQ(FrameOrderAveragePrecision({{0, 0}, {1, 0}, {0, 1}}, 2.0), 0.50);
  // Several predictions in one frame are accumulated together.
  EXPECT_DOUBLE_EQ(FrameOrderAveragePrecision({{2, 2}}, 4.0), 0.25);
}

}  // namespace
}  // namespace cpsim
