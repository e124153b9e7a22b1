// CI regression: the fixed seeded suite of tests/golden/regression.json must
// reproduce its golden metrics within the per-metric tolerances; the comparison
// rules; a mismatch prints a readable diff and `cpsim regress` exits 1; users
// make and check their own golden files (docs/report.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/report/ablation_report.h"
#include "sim/jobs/ablate_job.h"
#include "sim/jobs/regress_job.h"
#include "tests/cli/suite_cache.h"
#include "tests/testing/matchers.h"

namespace cpsim::cli {
namespace {

namespace fs = std::filesystem;

const fs::path kGolden = fs::path(CPSIM_SOURCE_DIR) / "tests" / "golden" / "regression.json";

struct Output {
  int code = -1;
  std::string out, err;
};

Output Cpsim(const std::string& args) {
  const fs::path dir =
      fs::temp_directory_path() / "cpsim_tests" / ("regress_run_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string cmd = std::string(CPSIM_BINARY_DIR) + "/cpsim " + args + " >" + (dir / "out").string() +
                          " 2>" + (dir / "err").string();
  const int status = std::system(cmd.c_str());
  Output o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  o.out = ReadFileBytes(dir / "out");
  o.err = ReadFileBytes(dir / "err");
  return o;
}

TEST(Regression, CiSuiteMatchesTheGoldenFile) {
  const GoldenFile golden = ReadGoldenFile(kGolden);
  ASSERT_EQ(golden.configs.size(), 4u);
  RegressOptions o;
  o.golden = kGolden;
  o.work = testing::TestTempDir();
  o.threads = 2;
  std::ostringstream log;
  const RegressionResult r = RunRegression(golden, o, log);
  EXPECT_EQ(r.compared, 4 * 7 * 9);  // 4 configs x (6 categories + mean) x (7 metrics + 2 counts)
  EXPECT_TRUE(r.ok()) << "metrics moved away from " << kGolden << " (if on purpose: tools/update-golden)\n"
                      << r.DiffTable();
}

GoldenFile TinyGolden() {
  GoldenFile g;
  g.categories = {"mug"};
  g.tolerances = DefaultGoldenTolerances();
  GoldenConfig c;
  c.name = "c";
  c.metrics = OrderedJson::parse(
      R"({"mug": {"ap_iou_50": 0.5, "mean_error_2d": 0.02, "ap_azimuth_15": 0.5, "ap_elevation_10": 1.0,
                  "mean_iou": 0.6, "mean_rel_dims_error": null, "recall": 1.0, "evaluated": 3, "matched": 2},
          "mean": {"ap_iou_50": 0.5, "mean_error_2d": 0.02, "ap_azimuth_15": 0.5, "ap_elevation_10": 1.0,
                  "mean_iou": 0.6, "mean_rel_dims_error": null, "recall": 1.0, "evaluated": 3, "matched": 2}})");
  g.configs.push_back(c);
  return g;
}

TEST(Regression, ComparisonRules) {
  const GoldenFile golden = TinyGolden();
  EXPECT_TRUE(CompareGolden(golden, golden).ok());
  EXPECT_EQ(CompareGolden(golden, golden).compared, 18);
  // Within tolerance: passes; just outside: one mismatch, named.
  GoldenFile got = golden;
  got.configs[0].metrics["mug"]["ap_iou_50"] = 0.5 + 0.0009;
  EXPECT_TRUE(CompareGolden(golden, got).ok());
  got.configs[0].metrics["mug"]["ap_iou_50"] = 0.5 + 0.0011;
  RegressionResult r = CompareGolden(golden, got);
  ASSERT_EQ(r.mismatches.size(), 1u);
  EXPECT_EQ(r.mismatches[0].config, "c");
  EXPECT_EQ(r.mismatches[0].metric, "ap_iou_50");
  EXPECT_EQ(r.mismatches[0].category, "mug");
  EXPECT_EQ(r.mismatches[0].golden, "0.5");
  EXPECT_EQ(r.mismatches[0].got, "0.5011");
  EXPECT_NE(r.DiffTable().find("| c | ap_iou_50 | mug | 0.5 | 0.5011 | 0.001 |"), std::string::npos)
      << r.DiffTable();
  // Counts must match exactly.
  got = golden;
  got.configs[0].metrics["mean"]["matched"] = 3;
  EXPECT_EQ(CompareGolden(golden, got).mismatches.size(), 1u);
  // Undefined on one side only is a mismatch; on both sides a match.
  got = golden;
  got.configs[0].metrics["mug"]["mean_rel_dims_error"] = 0.1;
  r = CompareGolden(golden, got);
  ASSERT_EQ(r.mismatches.size(), 1u);
  EXPECT_EQ(r.mismatches[0].golden, "null");
  got = golden;
  got.configs[0].metrics["mug"]["mean_iou"] = nullptr;
  EXPECT_EQ(CompareGolden(golden, got).mismatches.size(), 1u);
  // A category missing from the run: every value of it is reported missing.
  got = golden;
  got.configs[0].metrics.erase("mug");
  r = CompareGolden(golden, got);
  EXPECT_EQ(r.mismatches.size(), 9u);
  EXPECT_EQ(r.mismatches[0].got, "missing");
  // A configuration the golden file lacks.
  got = golden;
  got.configs.push_back(golden.configs[0]);
  got.configs.back().name = "extra";
  EXPECT_EQ(CompareGolden(golden, got).mismatches.size(), 1u);
}

TEST(Regression, GoldenFilesAreReadStrictly) {
  const fs::path dir = testing::TestTempDir();
  const std::string good = ReadFileBytes(kGolden);
  auto expect_error = [&](const std::string& text, const std::string& mention) {
    const fs::path f = dir / "g.json";
    WriteFileAtomic(f, text);
    try {
      ReadGoldenFile(f);
      ADD_FAILURE() << "accepted: " << mention;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(mention), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
    }
  };
  auto replace = [&](std::string s, const std::string& from, const std::string& to) {
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  expect_error(replace(good, "\"protocol\": \"centerpose\"", "\"protocol\": \"voc\""), "protocol");
  expect_error(replace(good, "\"description\"", "\"descripton\""), "descripton");
  expect_error(replace(good, "\"strategy\": \"disp_heatmap\"", "\"strategy\": \"nearest\""), "strategy");
  expect_error(replace(good, "\"ap_iou_50\": 0.001", "\"ap_iou_50\": -1"), "ap_iou_50");
  expect_error(replace(good, "\"recall\": 0.001,", ""), "recall");
  expect_error(replace(good, "cpsim-regression-golden", "cpsim-golden"), "format");
  const GoldenFile g = ReadGoldenFile(kGolden);
  // Round trip: what GoldenToJson writes reads back to the same file.
  EXPECT_EQ(DumpJson(GoldenToJson(g)), good);
}

TEST(Regression, CommandMakesChecksAndReportsARegression) {
  const fs::path dir = testing::TestTempDir();
  const fs::path golden = dir / "mine.json";
  const std::string data = testing::AllCategoriesSuite().string();
  // A user's own golden file (here for the oracle heads on a given suite).
  Output o = Cpsim("regress --golden " + golden.string() + " --update --data " + data +
                   " --heads oracle --strategy displacement --name mine --threads 2");
  ASSERT_EQ(o.code, 0) << o.err;
  ASSERT_TRUE(fs::exists(golden));
  o = Cpsim("regress --golden " + golden.string() + " --threads 2");
  EXPECT_EQ(o.code, 0) << o.out << o.err;
  EXPECT_NE(o.out.find("cpsim regress: OK, 99 values within tolerance"), std::string::npos) << o.out;
  // Move one value outside its tolerance: exit 1 and a readable diff.
  OrderedJson j = OrderedJson::parse(ReadFileBytes(golden));
  j["configs"][0]["metrics"]["mean"]["ap_iou_50"] = 0.5;
  j["configs"][0]["metrics"]["mug"]["matched"] = 0;
  WriteFileAtomic(golden, DumpJson(j));
  o = Cpsim("regress --golden " + golden.string() + " --threads 2");
  EXPECT_EQ(o.code, 1) << o.out << o.err;
  EXPECT_NE(o.out.find("REGRESSION, 2 of 99 values outside tolerance"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("| config | metric | category | golden | got | tolerance |"), std::string::npos)
      << o.out;
  EXPECT_NE(o.out.find("| mine | ap_iou_50 | mean | 0.5 | 1 | 0.001 |"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("| mine | matched | mug | 0 | 8 | 0 |"), std::string::npos) << o.out;
  // The golden file defines its configurations: options that would change them are refused.
  o = Cpsim("regress --golden " + golden.string() + " --heads synthetic:typical");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("--heads"), std::string::npos) << o.err;
  // A missing golden file without --update.
  o = Cpsim("regress --golden " + (dir / "none.json").string());
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("none.json"), std::string::npos) << o.err;
}

}  // namespace
}  // namespace cpsim::cli
