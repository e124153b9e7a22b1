// The streaming evaluator (docs/reference.md#evaluation; docs/evaluation.md).
//
//   Evaluator ev(EvalOptions::ForProtocol(Protocol::kCenterPose));
//   for each frame: ev.AddFrame(ground_truth, predictions);
//   EvalReport report = ev.Finish();
//
// AddFrame, per category present in the frame (GT targets, is_target = true,
// grouped by category; predictions by PredictedObject::category, "" meaning the
// frame's category):
//  1. A GT is kept iff visible_fraction > visibility_threshold. The frame counts
//     iff some kept GT has its projected centre (keypoint 0, normalised) strictly
//     inside (0, 1)^2 and lies in front of the camera (z > 0). Predictions of a
//     frame that does not count are not evaluated (counted as skipped), as in the
//     reference ("no negative examples").
//  2. Matching (matching.h) on normalised 2D corners: the reprojected PnP keypoints
//     (kps_pnp) of a pose-ok prediction; for a failed pose the detector's
//     displacement keypoints, only to report the nearest GT.
//  3. Per prediction, a record (records.h): matched and pose ok -> the metrics of
//     metrics.h / iou3d.h; otherwise every metric at its worst value
//     (EvalOptions::WorstValue) and outcome unmatched, duplicate, pose_failed or
//     invalid. Confidence = the detector score, 0 for unmatched when
//     unmatched_confidence_zero.
//     Symmetric GT (SymmetryRotations > 1): IoU = best over the predicted box
//     rotated about its up axis; azimuth/elevation errors and ADD/ADD-S from that
//     rotation; 2D error = minimum over the GT rotated about its up axis.
//     scale_ok false with require_metric_scale: IoU, ADD, ADD-S and the metric-scale
//     error are worst values (the symmetric rotation is then chosen on the box
//     rescaled about the camera centre to the GT height, which changes no 2D
//     projection or angle).
// Memory: the records (a few numbers per prediction) and per-category counters.
// Deterministic: the same frames in the same order give the same bytes.
#pragma once

#include <array>
#include <map>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/prediction.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/records.h"

namespace cpsim {

// AP curve and mean of one metric.
struct MetricResult {
  ThresholdArray thresholds{};
  // AP at each threshold; nullopt when the category has no GT in counted frames
  // (written as null / "n/a", never as a made-up 0).
  std::optional<ThresholdArray> ap;
  // Mean over matched predictions whose value was measured; nullopt if none.
  std::optional<double> mean;
  long long mean_count = 0;  // how many values the mean is over
};

// Prediction counts derived from the records (evaluated predictions only).
struct PredictionCounts {
  long long evaluated = 0;  // in counted frames
  long long matched = 0;    // outcome matched (metrics measured)
  long long unmatched = 0;
  long long duplicates = 0;  // strict protocol
  // Matched predictions whose GT a higher-ranked matched prediction of the same
  // frame had already matched: possible only under nearest matching (centerpose,
  // objectron), where each still counts as a true positive (recall can exceed 1).
  long long shared_gt = 0;
  long long pose_failed = 0;                       // pose_status != ok
  long long invalid = 0;                           // pose ok but non-finite output
  long long scale_failed = 0;                      // matched with scale_ok false
  std::map<std::string, long long> pose_failures;  // by PoseStatusName
};

struct CategoryReport {
  std::string category;  // "mean" for the mean row
  FrameCounts frames;
  PredictionCounts predictions;
  long long gt_denominator = 0;  // recall denominator: gt_kept (centerpose, strict) or gt_objects (objectron)
  std::array<MetricResult, kNumMetrics> metrics;
  // Mean 2D error over every evaluated prediction, worst values included.
  std::optional<double> mean_error_2d_all;

  // Paper Table I: AP at 0.5 3D IoU, mean 2D error (matched), AP at 15 deg
  // azimuth, AP at 10 deg elevation (bin 10 of each curve).
  std::optional<double> ApAt(Metric m, int bin = kHeadlineBin) const;
  std::optional<double> ApIou50() const { return ApAt(kMetricIou); }
  std::optional<double> MeanError2d() const { return metrics[kMetricError2d].mean; }
  std::optional<double> ApAzimuth15() const { return ApAt(kMetricAzimuth); }
  std::optional<double> ApElevation10() const { return ApAt(kMetricElevation); }
  // GT objects with at least one matched prediction (a GT matched by several
  // counts once): matched - shared_gt.
  long long GtDetected() const { return predictions.matched - predictions.shared_gt; }
  // Detection recall: GtDetected() / gt_denominator (nullopt without GT). For
  // the mean row, the sums' ratio; ablation tables average the categories'.
  std::optional<double> Recall() const {
    if (gt_denominator <= 0) return std::nullopt;
    return static_cast<double>(GtDetected()) / static_cast<double>(gt_denominator);
  }
};

struct EvalReport {
  EvalOptions options;  // options.protocol is the protocol every number follows
  long long frames = 0;
  std::vector<CategoryReport> categories;  // sorted by name
  // Mean over categories (the paper's "mean" row): each AP bin and each mean
  // averaged over the categories where it is defined; counts summed.
  CategoryReport mean;
};

// The report of a record set (one run, or merged shards).
EvalReport ComputeReport(const RecordSet& records);

class Evaluator {
 public:
  // Throws InputError naming the option if options.Check() fails.
  explicit Evaluator(const EvalOptions& options = EvalOptions());

  // Streams the full records (records.h) to `out` from now on; writes the header
  // at once. `out` must outlive the evaluator's use of it; nullptr stops streaming.
  void SetRecordsOutput(std::ostream* out);

  // Evaluates one frame. Throws InputError (source "<scene> frame <index>", key of
  // the offending field) on invalid ground truth, a non-finite score, an unknown
  // category name "", or (check_frame_keys) a prediction for another frame.
  void AddFrame(const FrameAnnotation& gt, const FramePrediction& pred);

  EvalReport Finish() const { return ComputeReport(records_); }
  const RecordSet& records() const { return records_; }
  const EvalOptions& options() const { return records_.options; }

 private:
  RecordSet records_;
  std::ostream* records_out_ = nullptr;
};

}  // namespace cpsim
