// The inference stage of the CLI: for every frame of a dataset or suite, the
// HeadSource's heads through the per-frame pipeline (pipeline/infer/frame_infer.h:
// Decoder -> PoseSolver -> ScaleRecovery -> PredictedObject). What `cpsim infer`,
// `cpsim run` and `cpsim ablate` call.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/prediction.h"
#include "pipeline/core/shard.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/head_source.h"
#include "pipeline/infer/frame_infer.h"
#include "pipeline/pose/pose_solver.h"
#include "pipeline/pose/scale.h"

namespace cpsim {

// The options of the per-frame pipeline (decode, pose, scale: --strategy, --dims,
// --scale, ...) plus where the heads come from and how the dataset loop runs.
struct InferOptions : FrameInferOptions {
  HeadSourceSpec heads;              // --heads
  HeadSourceOptions head_options;    // input size, resize mode, synthetic overrides, seed
  std::filesystem::path dump_heads;  // --dump-heads: write every frame's heads as .npy
  int threads = 0;                   // frames in parallel (0 = all); output does not depend on it
  Shard shard;  // --shard: only the (dataset, frame) jobs n with n % N == I (docs/cluster.md)

  // head_options, the per-frame options (a missing height named as --height),
  // threads.
  void Check() const;
  OrderedJson ToJson() const;  // written into the predictions' meta.json
};

// Runs inference on every frame of `datasets` (in dataset, frame order).
std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets,
                                           const InferOptions& options, InferSummary* summary = nullptr);
// The same with a head source built once by the caller (MakeHeadSource).
std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets,
                                           const HeadSource& source, const InferOptions& options,
                                           InferSummary* summary = nullptr);

// InferDatasets + WritePredictions into `out` (prepared with PrepareOutputDir(force)).
InferSummary RunInference(const std::filesystem::path& data, const std::filesystem::path& out,
                          const InferOptions& options, bool force);

// True when inference with these options reads a frame's image files: heads
// that run on the pixels (onnx:) or the depth-based scale (--scale depth).
bool InferReadsImages(const InferOptions& infer);

}  // namespace cpsim
