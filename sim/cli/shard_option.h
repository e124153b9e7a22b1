// The --shard / --shard-count options of render and infer (docs/cluster.md).
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "pipeline/core/shard.h"

namespace cpsim::cli {

// --shard-count N: the shard count for --shard auto where the scheduler does not
// give it (a Kubernetes Indexed Job), or to take a Slurm array index as the shard.
void AddShardCountOption(CLI::App* app, int* count);

// ResolveShard on the process environment. With --shard auto it prints one line
// to stderr naming the shard and where it came from (for per-task logs).
Shard ResolveShardOption(const std::string& text, int count, const std::string& command);

}  // namespace cpsim::cli
