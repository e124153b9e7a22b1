// Sharded render and infer through the real binary (docs/cluster.md): --shard
// auto from a Slurm array task's or a Kubernetes Indexed Job's environment,
// prediction shards merged into the single-machine folder, and the evaluation
// of merged predictions equal to the single-machine report, byte for byte.
// (tools/cluster/slurm-selftest runs the same on a real Slurm.)
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "tests/reliability/fixture.h"

namespace cpsim::reliability {
namespace {

constexpr const char* kSchedulerVariables[] = {
    "SLURM_JOB_ID",           "SLURM_ARRAY_JOB_ID",   "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",   "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_TASK_COUNT", "JOB_COMPLETION_INDEX", "CPSIM_SHARD_COUNT"};

// The scheduler variables the cpsim children see while it lives (and none other).
class SchedulerEnvironment {
 public:
  explicit SchedulerEnvironment(const std::map<std::string, std::string>& vars = {}) {
    Clear();
    for (const auto& [name, value] : vars) ::setenv(name.c_str(), value.c_str(), 1);
  }
  ~SchedulerEnvironment() { Clear(); }
  SchedulerEnvironment(const SchedulerEnvironment&) = delete;
  SchedulerEnvironment& operator=(const SchedulerEnvironment&) = delete;

 private:
  static void Clear() {
    for (const char* v : kSchedulerVariables) ::unsetenv(v);
  }
};

std::map<std::string, std::string> SlurmTask(int id, int min, int max, int count) {
  return {{"SLURM_JOB_ID", std::to_string(100 + id)},       {"SLURM_ARRAY_JOB_ID", "100"},
          {"SLURM_ARRAY_TASK_ID", std::to_string(id)},      {"SLURM_ARRAY_TASK_MIN", std::to_string(min)},
          {"SLURM_ARRAY_TASK_MAX", std::to_string(max)},    {"SLURM_ARRAY_TASK_STEP", "1"},
          {"SLURM_ARRAY_TASK_COUNT", std::to_string(count)}};
}

fs::path Base(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "cpsim_tests" /
                     ("reliability_cluster." + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<std::string> Render(const std::vector<std::string>& extra) {
  std::vector<std::string> a = {"render", "--scene", "tiny.yaml",  "--frames", "7",
                                "--seed", "4",       "--progress", "none"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

void ExpectSameTree(const fs::path& a, const fs::path& b) {
  const TreeDigest da = DigestTree(a);
  ASSERT_FALSE(da.empty()) << a;
  EXPECT_EQ(DiffTrees(da, DigestTree(b), a.string(), b.string()), "");
}

// Runs cpsim expecting exit 2 with one stderr line holding every piece of `expected`.
void ExpectRefused(const std::vector<std::string>& args, const fs::path& cwd,
                   const std::vector<std::string>& expected) {
  ChildSpec spec;
  spec.args = args;
  spec.cwd = cwd;
  const ChildOutput o = RunCpsim(spec);
  EXPECT_EQ(o.exit_code, 2) << o.Describe();
  EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << o.err;
  for (const auto& piece : expected)
    EXPECT_NE(o.err.find(piece), std::string::npos) << piece << " in " << o.err;
}

TEST(Cluster, RenderShardAutoFromSlurmAndKubernetesEqualsOneRun) {
  const fs::path base = Base("render");
  WriteText(base / "tiny.yaml", kTinyScene);
  {
    SchedulerEnvironment none;
    ASSERT_TRUE(RunOk(Render({"--out", "one"}), base));
  }
  // sbatch --array=1-3: tasks 1, 2, 3 are shards 0, 1, 2 of 3.
  for (int id = 1; id <= 3; ++id) {
    SchedulerEnvironment slurm(SlurmTask(id, 1, 3, 3));
    ChildOutput o;
    ASSERT_TRUE(RunOk(Render({"--out", "slurm/task" + std::to_string(id), "--shard", "auto"}), base, &o));
    EXPECT_NE(o.err.find("shard " + std::to_string(id - 1) + "/3 (Slurm array task"), std::string::npos)
        << o.err;
  }
  EXPECT_TRUE(fs::exists(base / "slurm/task1/frames/000006.json"));
  EXPECT_FALSE(fs::exists(base / "slurm/task1/frames/000001.json"));
  EXPECT_TRUE(fs::exists(base / "slurm/task3/frames/000005.json"));
  ASSERT_TRUE(RunOk({"merge", "--out", "slurm_merged", "slurm/task3", "slurm/task1", "slurm/task2"}, base));
  ExpectSameTree(base / "one", base / "slurm_merged");
  // A Kubernetes Indexed Job of 2 completions whose pods fill one shared folder.
  for (int index = 0; index < 2; ++index) {
    SchedulerEnvironment k8s({{"JOB_COMPLETION_INDEX", std::to_string(index)}, {"CPSIM_SHARD_COUNT", "2"}});
    ASSERT_TRUE(RunOk(Render({"--out", "k8s", "--shard", "auto"}), base));
  }
  ExpectSameTree(base / "one", base / "k8s");
}

TEST(Cluster, InferShardsMergeIntoTheSingleMachinePredictionsAndReport) {
  const fs::path base = Base("infer");
  WriteText(base / "tiny.yaml", kTinyScene);
  std::string cup = kTinyScene;
  cup.replace(cup.find("mug"), 3, "cup");
  WriteText(base / "cup2.yaml", cup);
  SchedulerEnvironment none;
  // A suite of two datasets (4 + 3 frames): shards split the 7 frames across both.
  fs::create_directories(base / "one");
  ASSERT_TRUE(RunOk(
      {"render", "--scene", "../tiny.yaml", "--frames", "4", "--out", "suite/tiny", "--progress", "none"},
      base / "one"));
  ASSERT_TRUE(RunOk(
      {"render", "--scene", "../cup2.yaml", "--frames", "3", "--out", "suite/cup2", "--progress", "none"},
      base / "one"));
  WriteSuiteIndex(base / "one" / "suite", {"tiny", "cup2"});
  CopyTree(base / "one" / "suite", base / "sharded" / "suite");
  const std::vector<std::string> infer = {"infer",     "--data", "suite", "--heads", "synthetic:typical",
                                          "--threads", "2"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = infer;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_TRUE(RunOk(with({"--out", "pred"}), base / "one"));
  ASSERT_TRUE(RunOk({"eval", "--data", "suite", "--pred", "pred", "--out", "report"}, base / "one"));

  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(RunOk(with({"--out", "p" + std::to_string(i), "--shard", std::to_string(i) + "/3"}),
                      base / "sharded"));
  }
  // 7 frames in 3 shards: 3, 2 and 2 lines.
  const std::string p0 = ReadText(base / "sharded/p0/predictions.jsonl");
  EXPECT_EQ(std::count(p0.begin(), p0.end(), '\n'), 3);
  const std::string p2 = ReadText(base / "sharded/p2/predictions.jsonl");
  EXPECT_EQ(std::count(p2.begin(), p2.end(), '\n'), 2);
  // Job 5 = cup2 frame 1 is in shard 2.
  EXPECT_NE(p2.find("\"frame_index\":1"), std::string::npos);
  ExpectRefused({"merge", "--out", "pred", "p0", "p2"}, base / "sharded", {"shard 1/3 is missing"});
  EXPECT_FALSE(fs::exists(base / "sharded/pred"));
  ASSERT_TRUE(RunOk({"merge", "--out", "pred", "p2", "p0", "p1"}, base / "sharded"));
  ExpectSameTree(base / "one/pred", base / "sharded/pred");
  ASSERT_TRUE(RunOk({"eval", "--data", "suite", "--pred", "pred", "--out", "report"}, base / "sharded"));
  ExpectSameTree(base / "one/report", base / "sharded/report");

  // The same through --shard auto in a Slurm array of 3 tasks from 0.
  for (int id = 0; id < 3; ++id) {
    SchedulerEnvironment slurm(SlurmTask(id, 0, 2, 3));
    ASSERT_TRUE(RunOk(with({"--out", "auto/q" + std::to_string(id), "--shard", "auto"}), base / "sharded"));
  }
  ASSERT_TRUE(RunOk({"merge", "--out", "pred_auto", "auto/q0", "auto/q1", "auto/q2"}, base / "sharded"));
  ExpectSameTree(base / "one/pred", base / "sharded/pred_auto");
}

TEST(Cluster, ShardAutoOutsideASchedulerIsOneClearError) {
  const fs::path base = Base("errors");
  WriteText(base / "tiny.yaml", kTinyScene);
  {
    SchedulerEnvironment none;
    ExpectRefused(Render({"--out", "r", "--shard", "auto"}), base,
                  {"--shard", "SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"});
    ExpectRefused(Render({"--out", "r", "--shard", "1/4", "--shard-count", "4"}), base, {"--shard-count"});
    ExpectRefused({"infer", "--data", "nowhere", "--out", "p", "--shard", "auto"}, base,
                  {"SLURM_ARRAY_TASK_ID"});
  }
  {
    SchedulerEnvironment job(std::map<std::string, std::string>{{"SLURM_JOB_ID", "12"}});
    ExpectRefused(Render({"--out", "r", "--shard", "auto"}), base, {"not an array", "--array"});
  }
  {
    SchedulerEnvironment uneven(SlurmTask(7, 3, 7, 2));  // sbatch --array=3,7
    ExpectRefused(Render({"--out", "r", "--shard", "auto"}), base,
                  {"SLURM_ARRAY_TASK_COUNT", "--shard-count"});
  }
  {
    SchedulerEnvironment k8s(std::map<std::string, std::string>{{"JOB_COMPLETION_INDEX", "1"}});
    ExpectRefused(Render({"--out", "r", "--shard", "auto"}), base, {"--shard-count", "CPSIM_SHARD_COUNT"});
  }
  EXPECT_FALSE(fs::exists(base / "r"));
  EXPECT_FALSE(fs::exists(base / "p"));
}

}  // namespace
}  // namespace cpsim::reliability
