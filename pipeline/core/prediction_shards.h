// Prediction shards: `cpsim infer --shard I/N` writes the predictions of the
// (dataset, frame) jobs n with n % N == I (n counts the frames of every dataset
// in evaluation order); `cpsim merge` interleaves the N shards back into the
// prediction folder one machine would have written, byte for byte
// (docs/cluster.md).
//
// A shard's meta.json is the single-machine one plus
//   info.shard = {"index": I, "count": N, "frames": T}
// (T = frames of the whole job), the last key of "info". Shard I holds
// ceil((T - I) / N) lines; line k of shard I is job I + k * N.
#pragma once

#include <filesystem>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/shard.h"

namespace cpsim {

// Frames of all datasets (the jobs a sharded inference splits).
long long CountFrames(const std::vector<DatasetIndex>& datasets);

// info.shard of a shard's meta.json.
OrderedJson PredictionShardJson(const Shard& shard, long long total_frames);

// True iff `dir` holds a prediction folder (meta.json, no dataset manifest.json).
bool IsPredictionFolder(const std::filesystem::path& dir);

// Merges the N prediction shards (given in any order, each exactly once) into
// `out` (prepared with PrepareOutputDir(force); removed again if it did not exist
// and the merge fails). Checks that the metadata agree apart from the shard and
// that every shard holds exactly its lines; the lines are copied verbatim (eval
// validates them against the dataset). Memory does not grow with the frames.
// Throws InputError naming the shard file and key or line at fault.
void MergePredictionShards(const std::vector<std::filesystem::path>& shards, const std::filesystem::path& out,
                           bool force);

}  // namespace cpsim
