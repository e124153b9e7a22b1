// The per-frame pipeline as one library call (docs/architecture.md): the heads
// of one image -> Decoder (pipeline/decode) -> PoseSolver, i.e. PnP or keypoint
// lifting (pipeline/pose) -> scale recovery -> one FramePrediction
// (pipeline/core/prediction.h). What `cpsim infer`, `cpsim run` and
// `cpsim ablate` run on every frame, and what the Python module's infer_frame and
// solve_pose wrap. Where the heads come from (oracle, synthetic network, .npy
// files, ONNX model: pipeline/heads/head_source.h) and the loop over a dataset's
// frames are the caller's.
//
// Frames and units: the outputs of prediction.h (image pixels of the frame's
// image; OpenCV camera frame, metres after a successful scale recovery).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/prediction.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/heads.h"
#include "pipeline/pose/pose_solver.h"
#include "pipeline/pose/scale.h"

namespace cpsim {

// Options of the per-frame pipeline (the decoding, pose and scale options of
// `cpsim infer`; docs/cli.md).
struct FrameInferOptions {
  // Decoding strategy, thresholds, soft-NMS, Sampling seed (pipeline/decode/decoder.h).
  DecodeOptions decode;
  // Dims source (predicted, gt, lifting), PnP and lifting settings, post-checks.
  PoseSolverOptions pose;
  // Metric scale recovery run on every pose that is ok.
  ScaleMethod scale = ScaleMethod::kPlane;
  // scale = kHeight: the known object height, metres (> 0 and finite).
  double known_height_m = 0.0;
  // scale = kGroundTruth: which ground-truth quantity of the nearest target fixes the scale.
  GtScaleMode gt_scale = GtScaleMode::kHeight;
  // scale = kPlane: ScaleFromGroundPlane settings.
  PlaneScaleOptions plane;
  // scale = kDepth: ScaleFromDepth settings.
  DepthScaleOptions depth;

  // Checks decode, pose, plane and depth (their own errors), then throws
  // InputError("infer options", "key 'known_height_m'", ...) for scale = kHeight
  // without a positive, finite height.
  void Check() const;
  // {"strategy", "decode": {...}, "dims", "post_checks", "scale", "height_m"
  // (scale = height only), "gt_scale" (scale = gt only)}: the provenance written
  // into a prediction folder's meta.json.
  OrderedJson ToJson() const;
};

// Counts over the frames run (what `cpsim infer` prints).
struct InferSummary {
  long long frames = 0;
  long long detections = 0;
  std::map<std::string, long long> pose_status;  // detections by PoseStatusName
  // Detections whose scale recovery ran (pose ok, scale != none): "ok", or
  // "<ScaleResult::method>: failed".
  std::map<std::string, long long> scale_status;

  // Adds another summary's counts to this one.
  void Add(const InferSummary& other);
};

// The ground-truth target nearest to a detection (smallest Frobenius norm of the
// 8x2 difference of normalised projected corners, using the detection's
// displacement keypoints); nullptr if the frame has no target. Used for the
// oracle dims (dims = gt) and the oracle scale (scale = gt).
const ObjectAnnotation* NearestTarget(const FrameAnnotation& gt, const PredictedObject& detection);

// What InferFrame needs besides the heads and the annotation.
struct FrameInput {
  // Copied into FramePrediction::dataset and frame_index; frame_index also seeds
  // the Sampling strategy (Decoder::Decode's frame_key).
  std::string dataset;
  long long frame_index = 0;
  // scale = kDepth: the frame's depth image (scale.h, DepthImageView: metres
  // along the optical axis, the intrinsics' image size). If depth.data is null,
  // load_depth (when set) is called once, and only if the frame has a detection,
  // so that a frame without detections reads no depth file; it may throw
  // InputError (no depth for this frame). No depth at all: every depth recovery
  // fails with status "no depth image" (a counted failure, not an error).
  DepthImageView depth;
  std::function<DepthImageView()> load_depth;
};

// One decoded detection through the pose stage and scale recovery: the
// detector fields (FillPredictedObject), then EstimatePose with the configured
// dims source (dims = gt uses NearestTarget's relative dims; with no target the
// pose is not run, message "no ground-truth target for the oracle dims"), then,
// for an ok pose and scale != none, the scale method (plane: frame.ground_plane;
// height: known_height_m; depth: `depth` and frame.intrinsics; gt: the nearest
// target, status "no ground-truth target" without one), ApplyScale and
// FillPrediction. category = frame.category; scale_method = ScaleMethodName.
// `summary` (optional) counts the detection.
// Reads from `frame`: intrinsics, ground_plane, category, and the target
// objects for the oracle dims and scale only (a frame from a real camera needs
// no objects unless dims or scale is gt).
PredictedObject PredictObject(const Detection& detection, const FrameAnnotation& frame,
                              const FrameInferOptions& options, const DepthImageView& depth = {},
                              InferSummary* summary = nullptr);

// One frame end to end: options.Check(), Decoder(options.decode).Decode(heads,
// input.frame_index), then PredictObject for every detection in the decoder's
// order. `summary` (optional) counts the frame and its detections. Throws
// InputError on bad options, bad heads (Decoder) and from input.load_depth.
// Deterministic: the result depends only on the arguments.
FramePrediction InferFrame(const Heads& heads, const FrameAnnotation& frame, const FrameInferOptions& options,
                           const FrameInput& input = {}, InferSummary* summary = nullptr);

}  // namespace cpsim
