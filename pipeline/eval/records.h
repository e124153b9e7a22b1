// Evaluation records: what the Evaluator keeps per prediction, and the JSON-lines
// file it can stream (docs/evaluation.md, "Records file").
//
// In memory a record is a few numbers (metric values, confidence, outcome, keys),
// so memory grows with the number of predictions only. Records of shards merge
// by concatenation (RecordSet::Append, or ReadRecordsFiles on the files in shard
// order): the report computed from merged records equals the report of one run
// over all frames (the frame order, which only the objectron protocol uses, is the
// concatenation order).
//
// Records file ("cpsim-eval-records", version 1), one JSON object per line:
//   {"format": "cpsim-eval-records", "version": 1, "options": {EvalOptions}}
//   {"type": "frame", "frame_seq", "dataset", "frame_index",
//    "categories": [{"category", "counted", "gt_objects", "gt_kept", "predictions"}]}
//   {"type": "prediction", "frame_seq", "dataset", "frame_index", "category",
//    "prediction_index", "outcome", "gt_instance_id" (-1 if none), "match_distance",
//    "confidence" (the ranking value), "score" (the detector's), "pose_status",
//    "scale_ok", "symmetry_rotations", "best_rotation_deg", one number per metric
//    (MetricName keys), "measured" (metric names whose value was measured, the
//    others are worst values), "pred_keypoints_3d" and "gt_keypoints_3d" (9x3,
//    camera frame, metres; null when not available)}
// A frame line precedes the prediction lines of that frame. frame_seq counts frame
// lines from 0 within the file.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "pipeline/core/prediction.h"
#include "pipeline/eval/eval_options.h"

namespace cpsim {

inline constexpr int kRecordsVersion = 1;

enum class PredictionOutcome {
  kMatched,  // matched to a kept GT, pose ok: metrics measured (3D ones worst if scale required and missing)
  kUnmatched,   // nearest GT not kept, or no GT: worst values
  kDuplicate,   // strict protocol: nearest GT already taken: worst values
  kPoseFailed,  // pose_status != ok: worst values (a miss, never dropped)
  kInvalid,     // pose "ok" but non-finite keypoints/dims: worst values
};
std::string PredictionOutcomeName(PredictionOutcome o);
PredictionOutcome ParsePredictionOutcome(const std::string& name, const JsonPath& at);

// What AP and the means need of one prediction.
struct PredictionRecord {
  int category_idx = 0;  // index into RecordSet::categories
  int dataset_idx = 0;   // index into RecordSet::datasets
  long long frame_index = 0;
  long long frame_seq = 0;   // position of the frame in evaluation order
  int prediction_index = 0;  // position in FramePrediction::objects
  // Nearest GT: index among the frame's GT objects of this category (-1 if none).
  // Identifies the GT a matched prediction took (PredictionCounts::shared_gt).
  int gt_index = -1;
  PredictionOutcome outcome = PredictionOutcome::kUnmatched;
  PoseStatus pose_status = PoseStatus::kNotRun;
  bool scale_ok = false;
  double confidence = 0.0;                   // ranking value (0 for unmatched under centerpose)
  std::array<double, kNumMetrics> values{};  // per Metric
  unsigned measured = 0;                     // bit m set iff values[m] was measured (not a worst value)

  bool Measured(Metric m) const { return (measured >> m) & 1u; }
};

// Counts from frames, per category (summed when records merge).
struct FrameCounts {
  long long frames = 0;               // frames where the category has GT targets or predictions
  long long frames_counted = 0;       // frames passing the counting rule (evaluated)
  long long gt_objects = 0;           // GT targets in counted frames
  long long gt_kept = 0;              // of which visible_fraction > threshold
  long long predictions = 0;          // predictions of the category, all frames
  long long predictions_skipped = 0;  // predictions in frames that do not count (not evaluated)
};

struct RecordSet {
  EvalOptions options;
  long long frames = 0;                 // frames added (AddFrame calls / frame lines)
  std::vector<std::string> categories;  // index -> name, in order of appearance
  std::vector<FrameCounts> counts;      // per category index
  std::vector<std::string> datasets;    // index -> name
  std::vector<PredictionRecord> predictions;

  // Index of a name, added if missing.
  int CategoryIndex(const std::string& name);
  int DatasetIndex(const std::string& name);
  // Appends `other` after this one (frame_seq shifted by `frames`). Throws
  // InputError(source, "options", ...) unless both were made with equal options.
  void Append(const RecordSet& other, const std::string& source = "records");

 private:
  std::map<std::string, int> category_index_;
  std::map<std::string, int> dataset_index_;
};

// The header line of a records file.
OrderedJson RecordsHeaderJson(const EvalOptions& options);
// Writes one JSON value as one line (compact; doubles round-trip exactly).
void WriteJsonLine(std::ostream& out, const OrderedJson& j);

// Reads a records file and appends it to *set (the first file read into an empty
// set defines its options; later ones must agree). Errors name the file and line.
void ReadRecordsFile(const std::filesystem::path& file, RecordSet* set);
// Reads and merges several files in the given (shard) order.
RecordSet ReadRecordsFiles(const std::vector<std::filesystem::path>& files);

}  // namespace cpsim
