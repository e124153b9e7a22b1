// `cpsim calibrate` end to end (docs/calibration.md): a preset file that
// --heads synthetic:FILE reads back, and bad input as one line, exit 2, nothing
// written or replaced.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "pipeline/heads/synthetic_network.h"
#include "tests/cli/suite_cache.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

struct Output {
  int code = -1;
  std::string out, err;
};

Output RunCpsim(const std::string& args, const std::filesystem::path& dir) {
  const std::string so = (dir / "stdout").string(), se = (dir / "stderr").string();
  const int status =
      std::system((std::string(CPSIM_BINARY_DIR) + "/cpsim " + args + " >" + so + " 2>" + se).c_str());
  Output o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream a(so), b(se);
  o.out.assign(std::istreambuf_iterator<char>(a), {});
  o.err.assign(std::istreambuf_iterator<char>(b), {});
  return o;
}

std::string Read(const std::filesystem::path& f) {
  std::ifstream in(f);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(CalibrateCli, WritesAPresetThatSyntheticFileRunsAndRefusesBadInput) {
  const auto data = testing::CachedSuite("calibrate", {"mug"}, 12, 5, 1) / "mug";
  const auto dir = testing::TestTempDir();
  const auto preset = dir / "net.preset.yaml";
  const std::string base = "calibrate --data " + data.string() +
                           " --heads synthetic:typical --synthetic disp_sigma=0.05 "
                           "--rounds 1 --repeats 1 --threads 2 ";
  Output o = RunCpsim(base + "--out " + preset.string() + " --report " + (dir / "r.md").string(), dir);
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("### Fitted parameters"), std::string::npos) << o.out;
  EXPECT_EQ(Read(dir / "r.md") + "\ncpsim calibrate: wrote " + preset.string() + ", " +
                (dir / "r.md").string() + "\n",
            o.out);
  const std::string text = Read(preset);
  const SyntheticPresetFile p = ParseSyntheticPresetFile(text, preset.string());
  EXPECT_GT(p.options.disp_sigma, 0.02);  // 12 frames: a rough value, but the measured one
  EXPECT_LT(p.options.disp_sigma, 0.1);
  EXPECT_FALSE(p.uncertainty.empty());
  // The preset drives the synthetic head source.
  o = RunCpsim("infer --data " + data.string() + " --heads synthetic:" + preset.string() + " --out " +
                   (dir / "pred").string(),
               dir);
  EXPECT_EQ(o.code, 0) << o.err;

  struct Case {
    std::string args, mention;
  };
  std::ofstream(dir / "notes.txt") << "mine\n";
  const std::vector<Case> bad = {
      {base + "--out " + preset.string(), "--force"},                            // exists
      {base + "--out " + (dir / "notes.txt").string() + " --force", "not one"},  // not a preset file
      {base + "--out " + (data / "p.yaml").string(), "--out"},                   // inside --data
      {"calibrate --data /nonexistent/d --heads synthetic:typical --out " + (dir / "n.yaml").string(),
       "/nonexistent/d"},
      {"calibrate --data " + data.string() + " --heads oracle --out " + (dir / "n.yaml").string(), "oracle"},
      {"calibrate --data " + data.string() + " --heads synthetic:/nonexistent/p.yaml --out " +
           (dir / "n.yaml").string(),
       "/nonexistent/p.yaml"},
  };
  for (const auto& c : bad) {
    o = RunCpsim(c.args, dir);
    EXPECT_EQ(o.code, 2) << c.args;
    EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << c.args << ": " << o.err;
    EXPECT_NE(o.err.find(c.mention), std::string::npos) << c.args << ": " << o.err;
  }
  EXPECT_EQ(Read(preset), text);                 // not replaced
  EXPECT_EQ(Read(dir / "notes.txt"), "mine\n");  // a foreign file left alone
  EXPECT_FALSE(std::filesystem::exists(dir / "n.yaml"));
  EXPECT_FALSE(std::filesystem::exists(data / "p.yaml"));
}

}  // namespace
}  // namespace cpsim
