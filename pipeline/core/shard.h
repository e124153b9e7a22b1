// Shards: which part of a job one process does (docs/cluster.md).
//
// Shard I of N owns the items whose index n satisfies n % N == I: frames for
// `cpsim render`, (dataset, frame) jobs in evaluation order for `cpsim infer`.
// `--shard auto` takes I and N from the batch scheduler's environment:
//   - a Slurm array job: I = (SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN) /
//     SLURM_ARRAY_TASK_STEP, N = SLURM_ARRAY_TASK_COUNT; the array must be evenly
//     spaced (--array=A-B or A-B:S, any %limit). With an explicit count
//     (--shard-count N) the array index itself is the shard index, so that a
//     subset of tasks (--array=3,7) can be resubmitted.
//   - a Kubernetes Indexed Job: I = JOB_COMPLETION_INDEX, N from --shard-count or
//     else the variable CPSIM_SHARD_COUNT (the Job's completions).
// Anything else (neither set, both set, malformed or inconsistent values) is an
// InputError naming the variable.
#pragma once

#include <functional>
#include <optional>
#include <string>

namespace cpsim {

inline constexpr int kMaxShards = 100000;

struct Shard {
  int index = 0;
  int count = 1;
  // "I/N" with 0 <= I < N <= kMaxShards; throws InputError(source, ...) otherwise.
  static Shard Parse(const std::string& text, const std::string& source = "--shard");
  bool Owns(long long item_index) const { return item_index % count == index; }
  std::string ToString() const { return std::to_string(index) + "/" + std::to_string(count); }
  bool operator==(const Shard&) const = default;
};

// Reads an environment variable (nullopt: not set). Injected so that tests can
// give any environment.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;
// The process environment (getenv).
EnvLookup ProcessEnvironment();

struct ResolvedShard {
  Shard shard;
  // Where I and N came from, for logs: "--shard 2/4", "Slurm array task
  // SLURM_ARRAY_TASK_ID=3 of SLURM_ARRAY_TASK_MIN=1..SLURM_ARRAY_TASK_MAX=4", ...
  std::string origin;
};

// `text` is "I/N" or "auto"; `count` is --shard-count (0 = not given), allowed
// only with "auto". Throws InputError naming the option or variable at fault.
ResolvedShard ResolveShard(const std::string& text, int count, const EnvLookup& env,
                           const std::string& source = "--shard");

}  // namespace cpsim
