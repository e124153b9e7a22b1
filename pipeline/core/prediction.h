// Predictions: what `cpsim infer` writes and `cpsim eval` reads (docs/formats.md).
//
// A prediction folder PRED holds
//   PRED/meta.json          {"format": "cpsim-predictions", "version": 1, "heads": ...,
//                            "strategy": ..., "dims": ..., "scale": ..., "options": {...}}
//   PRED/predictions.jsonl  one FramePrediction per line, in (dataset, frame) order.
// Frames and units: image quantities in pixels of the frame's image (convention
// of pipeline/core/camera.h); 3D quantities in the OpenCV camera frame, metres
// after scale recovery (unit-height model units when scale recovery is "none"
// or failed: see scale_ok).
#pragma once

#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "pipeline/core/json_io.h"
#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

inline constexpr int kPredictionVersion = 1;
// CenterPose's marker for an invalid heatmap keypoint (docs/reference.md, Decoding rule 7); kept
// unchanged through the mapping back to image pixels.
inline constexpr double kInvalidKeypoint = -10000.0;

// Outcome of pose estimation for one detection (a counted result, never NaN).
enum class PoseStatus {
  kOk,
  kTooFewPoints,  // fewer than 4 points for PnP
  kSolverFailed,  // the solver returned no solution or a non-finite one
  kBehindCamera,  // t_z < 0
  kPostCheck,     // rejected by the reference's post-checks (docs/reference.md#post-checks)
  kNotRun,        // pose estimation disabled
};
std::string PoseStatusName(PoseStatus s);
PoseStatus ParsePoseStatus(const std::string& name, const JsonPath& at);

struct PredictedObject {
  std::string category;
  // Detector output (CenterPose's fields), image pixels.
  double score = 0.0;  // confidence after soft-NMS: the value AP ranks by
  Vec2 ct = Vec2::Zero();
  Box2 bbox;
  std::array<Vec2, kNumVertices> kps_displacement_mean = ZeroArray<Vec2, kNumVertices>();
  std::array<Vec2, kNumVertices> kps_heatmap_mean =
      ZeroArray<Vec2, kNumVertices>();  // kInvalidKeypoint where invalid
  Vec3 obj_scale = Vec3::Ones();        // predicted relative dims (x/y, 1, z/y)
  // Pose.
  PoseStatus pose_status = PoseStatus::kNotRun;
  int pnp_points = 0;                        // points given to PnP
  Rigid3 cam_from_object;                    // OpenCV; translation metric iff scale_ok
  Vec3 dims = Vec3::Ones();                  // box dims used (relative dims times scale_factor)
  Keypoints2 kps_pnp = ZeroKeypoints2();     // reprojected keypoints, pixels (0 = projected centre)
  Keypoints3 kps_3d_cam = ZeroKeypoints3();  // camera frame
  double reprojection_error_px = 0.0;        // RMS over the PnP points
  // Scale recovery.
  std::string scale_method = "none";  // plane | height | depth | gt | none
  bool scale_ok = false;
  std::string scale_status = "not_run";
  double scale_factor = 1.0;  // metres per unit-height model unit

  bool PoseOk() const { return pose_status == PoseStatus::kOk; }
};

struct FramePrediction {
  std::string dataset;  // dataset (scene) name, as in its manifest
  long long frame_index = 0;
  std::vector<PredictedObject> objects;
};

OrderedJson ToJson(const PredictedObject& p);
// Validates every field (types, ranges; 3D values within +-1e6, 2D values within
// +-1e15 px, scale_factor in (0, 1e6], reprojection error >= 0; a pose_status ok
// box in front of the camera); throws InputError naming `at.file()` and the key.
PredictedObject PredictedObjectFromJson(const Json& j, const JsonPath& at);
OrderedJson ToJson(const FramePrediction& f);
FramePrediction FramePredictionFromJson(const Json& j, const JsonPath& at);

struct PredictionMeta {
  int version = kPredictionVersion;
  OrderedJson info = OrderedJson::object();  // heads, strategy, dims, scale, options
};

// Writes meta.json and predictions.jsonl atomically into `dir` (created).
void WritePredictions(const std::filesystem::path& dir, const PredictionMeta& meta,
                      const std::vector<FramePrediction>& frames);
PredictionMeta ReadPredictionMeta(const std::filesystem::path& dir);
// Streams predictions.jsonl, one frame at a time (memory does not grow with the
// number of frames). Errors name the file and line.
void ForEachPrediction(const std::filesystem::path& dir, const std::function<void(FramePrediction&&)>& fn);
std::vector<FramePrediction> ReadPredictions(const std::filesystem::path& dir);

}  // namespace cpsim
