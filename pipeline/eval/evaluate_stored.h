// Evaluation of stored predictions (pipeline/core/prediction.h: PRED/meta.json +
// PRED/predictions.jsonl) against a cpsim dataset or suite folder
// (pipeline/core/dataset_index.h). What `cpsim eval` runs.
//
// The predictions file is streamed one frame at a time; each line's (dataset,
// frame_index) selects the ground-truth frame (dataset = the manifest's scene
// name). Every frame of every dataset must have exactly one prediction line (a
// frame where nothing was detected has an empty objects list): an incomplete or
// mismatched predictions file is an InputError rather than silently lower recall.
// Frames are evaluated in the order of the predictions file.
#pragma once

#include <filesystem>
#include <ostream>

#include "pipeline/eval/evaluator.h"

namespace cpsim {

// Throws InputError naming the file and the offending entry (unknown dataset or
// frame, a frame given twice, frames without a prediction line), and everything
// the readers and Evaluator::AddFrame throw. `records_out`, if given, receives the
// records file (records.h).
EvalReport EvaluateStoredPredictions(const std::filesystem::path& dataset_or_suite,
                                     const std::filesystem::path& predictions_dir, const EvalOptions& options,
                                     std::ostream* records_out = nullptr);

}  // namespace cpsim
