// Shards and --shard auto: every scheduler environment cpsim maps, and every one
// it refuses (pipeline/core/shard.h, docs/cluster.md).
#include "pipeline/core/shard.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "pipeline/core/error.h"

namespace cpsim {
namespace {

EnvLookup Env(std::map<std::string, std::string> vars) {
  return [vars](const std::string& name) -> std::optional<std::string> {
    const auto it = vars.find(name);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
}

// A Slurm array task's variables as sbatch sets them.
std::map<std::string, std::string> Slurm(int id, int min, int max, int count, int step = 1) {
  return {{"SLURM_JOB_ID", "1234"},
          {"SLURM_ARRAY_JOB_ID", "1230"},
          {"SLURM_ARRAY_TASK_ID", std::to_string(id)},
          {"SLURM_ARRAY_TASK_MIN", std::to_string(min)},
          {"SLURM_ARRAY_TASK_MAX", std::to_string(max)},
          {"SLURM_ARRAY_TASK_STEP", std::to_string(step)},
          {"SLURM_ARRAY_TASK_COUNT", std::to_string(count)}};
}

// The InputError's what(), or "" if none was thrown.
std::string ErrorOf(const std::string& text, int count, const EnvLookup& env) {
  try {
    ResolveShard(text, count, env);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

Shard Resolve(const std::string& text, int count, const EnvLookup& env) {
  return ResolveShard(text, count, env).shard;
}

TEST(Shard, ParseAcceptsIOfNAndRefusesTheRest) {
  EXPECT_EQ(Shard::Parse("3/8"), (Shard{3, 8}));
  EXPECT_EQ(Shard::Parse("0/1"), (Shard{0, 1}));
  EXPECT_EQ(Shard::Parse("99999/100000"), (Shard{99999, 100000}));
  for (const char* bad : {"8/8", "-1/4", "1/0", "1of4", "1/4x", "x/4", "", "/", "1/", "0/100001"}) {
    EXPECT_THROW(Shard::Parse(bad), InputError) << bad;
  }
  EXPECT_EQ((Shard{2, 5}).ToString(), "2/5");
}

TEST(Shard, ShardsOfNPartitionTheItems) {
  for (int n : {1, 2, 3, 7}) {
    for (long long item = 0; item < 50; ++item) {
      int owners = 0;
      for (int i = 0; i < n; ++i) owners += Shard{i, n}.Owns(item) ? 1 : 0;
      EXPECT_EQ(owners, 1) << "item " << item << " of " << n << " shards";
    }
  }
}

TEST(ResolveShard, ExplicitShardIgnoresTheEnvironment) {
  EXPECT_EQ(Resolve("2/4", 0, Env(Slurm(0, 0, 7, 8))), (Shard{2, 4}));
  EXPECT_EQ(ResolveShard("2/4", 0, Env({})).origin, "--shard 2/4");
  // --shard-count belongs to auto only.
  EXPECT_NE(ErrorOf("2/4", 4, Env({})).find("--shard-count"), std::string::npos);
  EXPECT_NE(ErrorOf("4/4", 0, Env({})).find("--shard"), std::string::npos);
}

TEST(ResolveShard, SlurmArrayFromZero) {
  for (int id = 0; id < 4; ++id) EXPECT_EQ(Resolve("auto", 0, Env(Slurm(id, 0, 3, 4))), (Shard{id, 4}));
  const ResolvedShard r = ResolveShard("auto", 0, Env(Slurm(2, 0, 3, 4)));
  EXPECT_NE(r.origin.find("SLURM_ARRAY_TASK_ID=2"), std::string::npos) << r.origin;
}

TEST(ResolveShard, SlurmArrayFromOneSubtractsTheMinimum) {
  // sbatch --array=1-4
  for (int id = 1; id <= 4; ++id) EXPECT_EQ(Resolve("auto", 0, Env(Slurm(id, 1, 4, 4))), (Shard{id - 1, 4}));
  // sbatch --array=100-102
  EXPECT_EQ(Resolve("auto", 0, Env(Slurm(102, 100, 102, 3))), (Shard{2, 3}));
}

TEST(ResolveShard, SlurmSteppedArrayMapsToConsecutiveShards) {
  // sbatch --array=0-15:4 runs tasks 0, 4, 8, 12.
  EXPECT_EQ(Resolve("auto", 0, Env(Slurm(0, 0, 12, 4, 4))), (Shard{0, 4}));
  EXPECT_EQ(Resolve("auto", 0, Env(Slurm(8, 0, 12, 4, 4))), (Shard{2, 4}));
  EXPECT_EQ(Resolve("auto", 0, Env(Slurm(12, 0, 12, 4, 4))), (Shard{3, 4}));
  // sbatch --array=1-7:3 runs 1, 4, 7.
  EXPECT_EQ(Resolve("auto", 0, Env(Slurm(7, 1, 7, 3, 3))), (Shard{2, 3}));
  // A task off the step is not a task of this array.
  EXPECT_NE(ErrorOf("auto", 0, Env(Slurm(6, 0, 12, 4, 4))).find("SLURM_ARRAY_TASK_ID"), std::string::npos);
}

TEST(ResolveShard, SlurmWithoutStepVariableMeansStepOne) {
  auto vars = Slurm(3, 0, 4, 5);
  vars.erase("SLURM_ARRAY_TASK_STEP");
  EXPECT_EQ(Resolve("auto", 0, Env(vars)), (Shard{3, 5}));
}

TEST(ResolveShard, SlurmUnevenListIsRefusedWithTheWayOut) {
  // sbatch --array=3,7 (a resubmission of two tasks): min 3, max 7, count 2.
  const std::string e = ErrorOf("auto", 0, Env(Slurm(7, 3, 7, 2, 1)));
  EXPECT_NE(e.find("SLURM_ARRAY_TASK_COUNT"), std::string::npos) << e;
  EXPECT_NE(e.find("evenly spaced"), std::string::npos) << e;
  EXPECT_NE(e.find("--shard-count"), std::string::npos) << e;
  // sbatch --array=0,1,5: min 0, max 5, count 3.
  EXPECT_NE(ErrorOf("auto", 0, Env(Slurm(5, 0, 5, 3, 1))), "");
  // With the count given, the array index is the shard index.
  EXPECT_EQ(Resolve("auto", 16, Env(Slurm(7, 3, 7, 2, 1))), (Shard{7, 16}));
  EXPECT_EQ(Resolve("auto", 16, Env(Slurm(3, 3, 7, 2, 1))), (Shard{3, 16}));
  EXPECT_NE(ErrorOf("auto", 16, Env(Slurm(16, 16, 16, 1))).find("--shard-count"), std::string::npos);
}

TEST(ResolveShard, SlurmMissingOrMalformedVariablesAreNamed) {
  auto vars = Slurm(1, 0, 3, 4);
  vars.erase("SLURM_ARRAY_TASK_COUNT");
  EXPECT_NE(ErrorOf("auto", 0, Env(vars)).find("SLURM_ARRAY_TASK_COUNT"), std::string::npos);
  vars = Slurm(1, 0, 3, 4);
  vars.erase("SLURM_ARRAY_TASK_MIN");
  EXPECT_NE(ErrorOf("auto", 0, Env(vars)).find("SLURM_ARRAY_TASK_MIN"), std::string::npos);
  for (const char* bad : {"", "x", "-1", "1.5", " 1", "99999999999"}) {
    vars = Slurm(1, 0, 3, 4);
    vars["SLURM_ARRAY_TASK_ID"] = bad;
    const std::string e = ErrorOf("auto", 0, Env(vars));
    EXPECT_NE(e.find("SLURM_ARRAY_TASK_ID"), std::string::npos) << "'" << bad << "': " << e;
  }
  vars = Slurm(1, 0, 3, 4);
  vars["SLURM_ARRAY_TASK_MAX"] = "abc";
  EXPECT_NE(ErrorOf("auto", 0, Env(vars)).find("SLURM_ARRAY_TASK_MAX"), std::string::npos);
  // A task outside [min, max].
  EXPECT_NE(ErrorOf("auto", 0, Env(Slurm(9, 0, 3, 4))).find("SLURM_ARRAY_TASK_ID"), std::string::npos);
  // More tasks than cpsim's shard limit.
  EXPECT_NE(ErrorOf("auto", 0, Env(Slurm(0, 0, 199999, 200000))).find("SLURM_ARRAY_TASK_COUNT"),
            std::string::npos);
}

TEST(ResolveShard, SlurmJobThatIsNotAnArray) {
  const std::string e = ErrorOf("auto", 0, Env({{"SLURM_JOB_ID", "77"}}));
  EXPECT_NE(e.find("not an array"), std::string::npos) << e;
  EXPECT_NE(e.find("--array"), std::string::npos) << e;
}

TEST(ResolveShard, KubernetesIndexedJobCountFromOptionOrVariable) {
  EXPECT_EQ(Resolve("auto", 8, Env({{"JOB_COMPLETION_INDEX", "3"}})), (Shard{3, 8}));
  EXPECT_EQ(Resolve("auto", 0, Env({{"JOB_COMPLETION_INDEX", "3"}, {"CPSIM_SHARD_COUNT", "8"}})),
            (Shard{3, 8}));
  // The option wins over the variable.
  EXPECT_EQ(Resolve("auto", 5, Env({{"JOB_COMPLETION_INDEX", "3"}, {"CPSIM_SHARD_COUNT", "8"}})),
            (Shard{3, 5}));
  EXPECT_EQ(Resolve("auto", 1, Env({{"JOB_COMPLETION_INDEX", "0"}})), (Shard{0, 1}));
}

TEST(ResolveShard, KubernetesErrorsNameTheVariable) {
  std::string e = ErrorOf("auto", 0, Env({{"JOB_COMPLETION_INDEX", "3"}}));
  EXPECT_NE(e.find("--shard-count"), std::string::npos) << e;
  EXPECT_NE(e.find("CPSIM_SHARD_COUNT"), std::string::npos) << e;
  e = ErrorOf("auto", 0, Env({{"JOB_COMPLETION_INDEX", "8"}, {"CPSIM_SHARD_COUNT", "8"}}));
  EXPECT_NE(e.find("CPSIM_SHARD_COUNT"), std::string::npos) << e;
  e = ErrorOf("auto", 4, Env({{"JOB_COMPLETION_INDEX", "4"}}));
  EXPECT_NE(e.find("--shard-count"), std::string::npos) << e;
  for (const char* bad : {"0", "x", "-2", "100001"}) {
    e = ErrorOf("auto", 0, Env({{"JOB_COMPLETION_INDEX", "0"}, {"CPSIM_SHARD_COUNT", bad}}));
    EXPECT_NE(e.find("CPSIM_SHARD_COUNT"), std::string::npos) << bad << ": " << e;
  }
  e = ErrorOf("auto", 4, Env({{"JOB_COMPLETION_INDEX", "one"}}));
  EXPECT_NE(e.find("JOB_COMPLETION_INDEX"), std::string::npos) << e;
}

TEST(ResolveShard, NoSchedulerOrTwoSchedulers) {
  std::string e = ErrorOf("auto", 0, Env({}));
  EXPECT_NE(e.find("SLURM_ARRAY_TASK_ID"), std::string::npos) << e;
  EXPECT_NE(e.find("JOB_COMPLETION_INDEX"), std::string::npos) << e;
  EXPECT_EQ(e.rfind("--shard:", 0), 0u) << e;
  auto both = Slurm(0, 0, 3, 4);
  both["JOB_COMPLETION_INDEX"] = "0";
  e = ErrorOf("auto", 0, Env(both));
  EXPECT_NE(e.find("both"), std::string::npos) << e;
  // A count alone is no scheduler.
  EXPECT_NE(ErrorOf("auto", 4, Env({{"CPSIM_SHARD_COUNT", "4"}})), "");
}

TEST(ResolveShard, EveryTaskOfAnArrayGetsADistinctShard) {
  // Whatever the array's form, its tasks map one to one onto 0..N-1.
  struct Array {
    int min, step, count;
  };
  for (const Array a : {Array{0, 1, 5}, Array{1, 1, 5}, Array{10, 3, 4}, Array{0, 7, 1}}) {
    std::set<int> seen;
    const int max = a.min + (a.count - 1) * a.step;
    for (int id = a.min; id <= max; id += a.step) {
      const Shard s = Resolve("auto", 0, Env(Slurm(id, a.min, max, a.count, a.step)));
      EXPECT_EQ(s.count, a.count);
      seen.insert(s.index);
    }
    EXPECT_EQ(static_cast<int>(seen.size()), a.count);
    EXPECT_EQ(*seen.begin(), 0);
    EXPECT_EQ(*seen.rbegin(), a.count - 1);
  }
}

}  // namespace
}  // namespace cpsim
