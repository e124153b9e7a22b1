// The inference stage of the CLI (ARCHITECTURE.md data flow): for every frame of
// a dataset or suite, HeadSource -> Decoder -> PoseSolver -> ScaleRecovery ->
// PredictedObject. What `cpsim infer`, `cpsim run` and `cpsim ablate` call.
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
#include "pipeline/pose/pose_solver.h"
#include "pipeline/pose/scale.h"

namespace cpsim::cli {

enum class ScaleMethod { kPlane, kHeight, kDepth, kGroundTruth, kNone };
// "plane", "height", "depth", "gt", "none".
std::string ScaleMethodName(ScaleMethod m);
ScaleMethod ParseScaleMethod(const std::string& name, const std::string& source = "--scale");

struct InferOptions {
  HeadSourceSpec heads;            // --heads
  HeadSourceOptions head_options;  // input size, resize mode, synthetic overrides, seed
  DecodeOptions decode;            // --strategy and decoder settings
  PoseSolverOptions pose;          // --dims, post-checks
  ScaleMethod scale = ScaleMethod::kPlane;  // --scale
  double known_height_m = 0.0;     // --height (scale = height), metres
  GtScaleMode gt_scale = GtScaleMode::kHeight;  // scale = gt: which ground-truth quantity
  PlaneScaleOptions plane;
  DepthScaleOptions depth;
  std::filesystem::path dump_heads;  // --dump-heads: write every frame's heads as .npy
  int threads = 0;                   // frames in parallel (0 = all); output does not depend on it
  Shard shard;                       // --shard: only the (dataset, frame) jobs n with n % N == I (docs/cluster.md)

  void Check() const;
  OrderedJson ToJson() const;  // written into the predictions' meta.json
};

struct InferSummary {
  long long frames = 0;
  long long detections = 0;
  std::map<std::string, long long> pose_status;   // by PoseStatusName
  std::map<std::string, long long> scale_status;  // by status line of failed recoveries ("ok" too)
};

// The ground-truth target nearest to a detection (smallest Frobenius norm of the
// 8x2 difference of normalised projected corners, using the detection's
// displacement keypoints); nullptr if the frame has no target. Used for the
// oracle dims and oracle scale ablations.
const ObjectAnnotation* NearestTarget(const FrameAnnotation& gt, const PredictedObject& detection);

// Runs inference on every frame of `datasets` (in dataset, frame order).
std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets, const InferOptions& options,
                                           InferSummary* summary = nullptr);
// The same with a head source built once by the caller (MakeHeadSource).
std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets, const HeadSource& source,
                                           const InferOptions& options, InferSummary* summary = nullptr);

// InferDatasets + WritePredictions into `out` (prepared with PrepareOutputDir(force)).
InferSummary RunInference(const std::filesystem::path& data, const std::filesystem::path& out,
                          const InferOptions& options, bool force);

}  // namespace cpsim::cli
