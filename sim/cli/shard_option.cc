#include "sim/cli/shard_option.h"

#include <iostream>

namespace cpsim::cli {

void AddShardCountOption(CLI::App* app, int* count) {
  app->add_option(
         "--shard-count", *count,
         "With --shard auto: the number of shards N (a Kubernetes Indexed Job's completions; default: the "
         "variable CPSIM_SHARD_COUNT). In a Slurm array it makes SLURM_ARRAY_TASK_ID the shard index "
         "(for resubmitting selected tasks)")
      ->check(CLI::Range(1, kMaxShards));
}

Shard ResolveShardOption(const std::string& text, int count, const std::string& command) {
  const ResolvedShard r = ResolveShard(text, count, ProcessEnvironment());
  if (text == "auto")
    std::cerr << "cpsim " << command << ": shard " << r.shard.ToString() << " (" << r.origin << ")\n";
  return r.shard;
}

}  // namespace cpsim::cli
