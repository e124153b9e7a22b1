// Evaluation protocols, metrics and options (docs/reference.md#evaluation and
// Defects items 7 and 8; docs/evaluation.md).
//
// Every report states its protocol; the options below are written into each
// report and records file, and records merge only when they agree.
//
// Protocols (presets of EvalOptions; each field can still be changed):
//  - centerpose (default): CenterPose's evaluation of the Objectron metrics.
//    Predictions match the nearest GT (not one-to-one, duplicates all count);
//    unmatched predictions score worst with confidence 0; AP pools all
//    predictions ranked by confidence; recall denominator = GT with
//    visible_fraction > threshold in counted frames; symmetric categories swept.
//  - objectron: Objectron's own eval.py/metrics.py: same matching, AP accumulated
//    in frame order (no ranking, so it depends on the order of frames), recall
//    denominator = every GT target of a counted frame (its len(instances)), 2D
//    thresholds 0..20 (§8.7), no symmetry handling.
//  - strict: like centerpose, but one-to-one: predictions in confidence order
//    take their nearest GT, a GT at most once; a prediction whose nearest GT is
//    taken is a duplicate, a false positive at its own confidence; unmatched
//    predictions keep their confidence.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/eval/iou3d.h"

namespace cpsim {

enum class Protocol { kCenterPose, kObjectron, kStrict };
std::string ProtocolName(Protocol p);  // "centerpose", "objectron", "strict"
// Throws InputError(source, key, ...) for an unknown name.
Protocol ParseProtocol(const std::string& name, const std::string& source = "eval options",
                       const std::string& key = "protocol");

// The per-prediction metrics, in the order every table and record uses.
enum Metric : int {
  kMetricIou = 0,    // 3D IoU (fraction), higher is better
  kMetricError2d,    // mean corner distance, normalised image units
  kMetricAzimuth,    // azimuth error, degrees
  kMetricElevation,  // elevation error, degrees
  kMetricRelDims,    // relative dims error sum_k |r_pred - r_gt| / r_gt (Table III)
  kMetricScale,      // metric-scale error |h_pred - h_gt| / h_gt (recovered scale)
  kMetricAdd,        // ADD, metres
  kMetricAddS,       // ADD-S, metres
  kNumMetrics
};
// Stable identifiers ("iou", "error_2d", "azimuth_error_deg", "elevation_error_deg",
// "rel_dims_error", "metric_scale_error", "add", "adds").
const char* MetricName(Metric m);
// True for IoU (hit iff value >= threshold); false for errors (hit iff value <= threshold).
bool MetricHigherIsBetter(Metric m);
// Whether `value` is a hit at `threshold` (higher_is_better = MetricHigherIsBetter(m)).
inline bool IsHit(double value, double threshold, bool higher_is_better) {
  return higher_is_better ? value >= threshold : value <= threshold;
}

// Symmetric-object rule (docs/reference.md#symmetric): the predicted box is swept about its up axis
// for IoU and viewpoint, the GT about its up axis for the 2D error.
struct SymmetryOptions {
  // Apply the rule at all (the objectron preset turns it off, as its code has none).
  bool enabled = true;
  // Categories always treated as continuously symmetric about y.
  std::vector<std::string> categories = {"bottle", "cup"};
  // Mugs too ("for a fair comparison", docs/reference.md#symmetric): category "mug", or "cup" whose
  // attributes say "mug": true.
  bool mugs = true;
  // Also use the GT's own Symmetry: continuous_y -> `rotations` steps,
  // discrete_y -> `order` steps of 2 pi / order.
  bool use_annotation = true;
  // N of the continuous sweep: angles 2 pi i / N, i = 0..N-1 (docs/reference.md, Defects item 8). >= 1.
  int rotations = 100;

  void Check() const;
};

// Number of sweep steps for this GT object (1 = not symmetric).
int SymmetryRotations(const ObjectAnnotation& gt, const SymmetryOptions& options);

struct EvalOptions {
  // Which protocol (see the file comment); ForProtocol() sets the preset fields.
  Protocol protocol = Protocol::kCenterPose;
  // A GT is kept (can be matched, counts in recall) iff visible_fraction > this.
  double visibility_threshold = 0.1;
  // AP threshold ranges: linspace(0, max, 21) each. The 2D range is 0.1
  // (normalised units) for centerpose/strict and 20 for objectron (docs/reference.md, Defects item 7).
  double max_error_2d = 0.1;
  double max_azimuth_deg = 30.0;
  double max_elevation_deg = 20.0;
  double max_rel_dims_error = 1.0;
  double max_metric_scale_error = 1.0;
  double max_add_m = 1.0;
  double max_adds_m = 1.0;
  // Unmatched predictions (nearest GT not kept) rank with confidence 0 (CenterPose).
  bool unmatched_confidence_zero = true;
  // 3D metrics (IoU, ADD, ADD-S) need a metric pose: a prediction whose scale was
  // not recovered (scale_ok false) gets their worst values. false: compare the
  // unit-height box as it is.
  bool require_metric_scale = true;
  // AddFrame checks that the prediction's (dataset, frame_index) is the GT's.
  bool check_frame_keys = true;
  SymmetryOptions symmetry;
  Iou3dOptions iou;

  // The preset of a protocol (defaults above are centerpose's).
  static EvalOptions ForProtocol(Protocol p);
  // AP range of a metric (IoU: 1).
  double MaxValue(Metric m) const;
  // Value given to an unmatched or failed prediction: IoU 0, errors their range maximum.
  double WorstValue(Metric m) const;
  // Throws InputError("eval options", "<field>", ...) naming the violated option.
  void Check() const;
  OrderedJson ToJson() const;
  // Reads what ToJson wrote (strict: every key required, no unknown key).
  static EvalOptions FromJson(const Json& j, const JsonPath& at);
};

// Number of AP thresholds per metric and the headline bin (0.5 IoU, 15 deg, 10 deg).
inline constexpr int kNumThresholds = 21;
inline constexpr int kHeadlineBin = 10;
using ThresholdArray = std::array<double, kNumThresholds>;
// numpy.linspace(0, max, 21): t_i = i * (max / 20), last = max exactly.
ThresholdArray LinspaceThresholds(double max);

}  // namespace cpsim
