// External predictions: the minimal format in which another pipeline (a fork of
// CenterPose, an Isaac ROS node, a DOPE-like model) hands its detections to
// `cpsim eval` and the Python `evaluate` (docs/formats.md, "External
// predictions"). cpsim's own format (prediction.h) carries some twenty fields
// per detection; this one carries what the metrics need:
//
//   PRED/meta.json          {"format": "cpsim-external-predictions", "version": 1,
//                            "units": "metres" | "unit_height", "source": "free text" (optional)}
//   PRED/predictions.jsonl  {"dataset": NAME, "frame_index": N, "objects": [OBJECT, ...]}, one line per frame
//   OBJECT                  {"score": s,                          required, [0, 1]: what AP ranks by
//                            "category": "mug",                   optional ("" or absent: the frame's
//                            category) "pose": {"quaternion_xyzw": [x, y, z, w], "translation": [x, y, z]},
//                            "dims": [x, y, z],                   the box: object -> OpenCV camera frame, its
//                            sides
//                              or
//                            "keypoints_3d": 9 x [x, y, z],       centre + 8 corners, Objectron order, camera
//                            frame "keypoints_2d": 9 x [u, v]}          optional, pixels; default: the box's
//                            projection
//
// Frames and units: the OpenCV camera frame of the frame's annotation (x right,
// y down, z forward), the object frame of docs/frames.md (y up along the box's
// height); translations and dims in metres when units is "metres" (the 3D IoU,
// ADD and metric-scale error are measured), in units of the box's height when
// "unit_height" (scale unknown: those metrics count as failed under protocols
// that require metric scale; 2D error, azimuth and elevation are measured).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/prediction.h"

namespace cpsim {

inline constexpr char kExternalPredictionFormat[] = "cpsim-external-predictions";
inline constexpr int kExternalPredictionVersion = 1;

enum class ExternalUnits { kMetres, kUnitHeight };

struct ExternalPredictionMeta {
  ExternalUnits units = ExternalUnits::kMetres;
  std::string source;
};

struct ExternalObject {
  std::string category;
  double score = 0.0;
  Box3 box;  // camera_from_box and dims (fitted when given as keypoints_3d)
  std::optional<Keypoints2> keypoints_2d;
};

struct ExternalFrame {
  std::string dataset;
  long long frame_index = 0;
  std::vector<ExternalObject> objects;
};

// The "format" of a prediction folder's meta.json: "cpsim-predictions" or
// kExternalPredictionFormat; anything else is an InputError naming both.
std::string PredictionFolderFormat(const std::filesystem::path& dir);

ExternalPredictionMeta ReadExternalPredictionMeta(const std::filesystem::path& dir);
// Every field checked: score in [0, 1]; a unit quaternion; dims in (0, 1e6];
// the box in front of the camera (centre z > 0); keypoints_3d within 1e-3 of
// the sides of the box fitted to them (FitBox, cuboid.h) or refused as not a
// cuboid; 2D values within +-1e15 px. Errors name the file, line and key.
ExternalFrame ExternalFrameFromJson(const Json& j, const JsonPath& at);
// Streams predictions.jsonl one frame at a time.
void ForEachExternalPrediction(const std::filesystem::path& dir,
                               const std::function<void(ExternalFrame&&)>& fn);

// The PredictedObject cpsim's evaluator reads: pose ok, cam_from_object and
// dims of the box, kps_3d_cam its keypoints, kps_pnp the given keypoints_2d or
// the projection with `intrinsics`, ct = kps_pnp[0], the displacement keypoints
// = kps_pnp[1..8], bbox their bounds, obj_scale the relative dims, scale_method
// "external", scale_ok = (units == metres), scale_factor = dims.y.
PredictedObject ToPredictedObject(const ExternalObject& object, ExternalUnits units,
                                  const Intrinsics& intrinsics);
FramePrediction ToFramePrediction(const ExternalFrame& frame, ExternalUnits units,
                                  const Intrinsics& intrinsics);

// Writes meta.json and predictions.jsonl (atomically, as WritePredictions);
// objects are written with pose + dims (and keypoints_2d when set).
void WriteExternalPredictions(const std::filesystem::path& dir, const ExternalPredictionMeta& meta,
                              const std::vector<ExternalFrame>& frames);

}  // namespace cpsim
