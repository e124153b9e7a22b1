// The whole slice, end to end: render a small suite, oracle heads, Disp.+Heatmap
// decoding, PnP with the predicted relative dims, ground-plane scale, Objectron
// metrics (foundation issue: the thresholds the main job must meet with oracle heads).
#include <gtest/gtest.h>

#include <sstream>

#include "sim/jobs/run_job.h"
#include "tests/testing/matchers.h"

namespace cpsim::cli {
namespace {

TEST(Pipeline, OracleHeadsMeetTheFoundationThresholds) {
  RunOptions o;
  o.out = testing::TestTempDir() / "run";
  o.categories = {"cereal_box", "bottle"};
  o.frames = 8;
  o.seed = 3;
  o.infer.heads = ParseHeadSourceSpec("oracle");
  o.threads = 2;
  o.progress = sim::ProgressMode::kNone;
  std::ostringstream log;
  const RunResult r = RunMainJob(o, log);
  ASSERT_EQ(r.report.categories.size(), 2u);
  for (const CategoryReport& c : r.report.categories) {
    SCOPED_TRACE(c.category);
    ASSERT_TRUE(c.ApIou50().has_value());
    EXPECT_EQ(*c.ApIou50(), 1.0);
    ASSERT_TRUE(c.metrics[kMetricIou].mean.has_value());
    EXPECT_GE(*c.metrics[kMetricIou].mean, 0.95);
    ASSERT_TRUE(c.MeanError2d().has_value());
    EXPECT_LE(*c.MeanError2d(), 0.003);
    EXPECT_GT(c.predictions.matched, 0);
    EXPECT_EQ(c.predictions.pose_failed, 0);
  }
  EXPECT_TRUE(std::filesystem::exists(o.out / "report" / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(o.out / "data" / "suite.json"));
}

}  // namespace
}  // namespace cpsim::cli
