// The metrics of an ablation (docs/ablation.md): what every table, sweep and
// golden file reports for one configuration (heads x decoding strategy x dims
// source), taken from the evaluator's report (pipeline/eval/evaluator.h).
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/prediction.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/records.h"
#include "pipeline/infer/dataset_infer.h"
#include "pipeline/pose/pose_solver.h"

namespace cpsim {

// The metrics every ablation table, sweep and golden file uses. Definitions:
// the EvalReport's (docs/evaluation.md); kRecall is CategoryReport::Recall.
enum class AblationMetric {
  kApIou50,           // AP at 3D IoU 0.5 (Table I / II / III headline)
  kMeanError2d,       // mean 2D error over matched predictions, normalised image units
  kApAzimuth15,       // AP at 15 degrees azimuth error
  kApElevation10,     // AP at 10 degrees elevation error
  kMeanIou,           // mean 3D IoU over matched predictions
  kMeanRelDimsError,  // mean relative-dims error over matched predictions (Table III "dim. error")
  kRecall,  // detection recall: GT with at least one matched (pose ok) prediction / recall denominator
};
inline constexpr int kNumAblationMetrics = 7;
// Every metric, in enum order.
inline constexpr std::array<AblationMetric, kNumAblationMetrics> kAllAblationMetrics = {
    AblationMetric::kApIou50,       AblationMetric::kMeanError2d, AblationMetric::kApAzimuth15,
    AblationMetric::kApElevation10, AblationMetric::kMeanIou,     AblationMetric::kMeanRelDimsError,
    AblationMetric::kRecall};
// Stable identifiers: "ap_iou_50", "mean_error_2d", "ap_azimuth_15",
// "ap_elevation_10", "mean_iou", "mean_rel_dims_error", "recall".
const char* AblationMetricName(AblationMetric m);
// Short table heading ("AP@0.5", "2D err", ...).
const char* AblationMetricLabel(AblationMetric m);
// Inverse of AblationMetricName; throws InputError(source, key, ...) otherwise.
AblationMetric ParseAblationMetric(const std::string& name, const std::string& source,
                                   const std::string& key);

struct AblationMetrics {
  std::array<std::optional<double>, kNumAblationMetrics> values{};  // by AblationMetric
  long long gt = 0;           // recall denominator (EvalReport gt_denominator)
  long long evaluated = 0;    // predictions evaluated
  long long matched = 0;      // predictions with outcome matched
  long long pose_failed = 0;  // predictions whose pose failed

  std::optional<double> Get(AblationMetric m) const { return values[static_cast<size_t>(m)]; }
};

// One evaluated configuration (heads variant x strategy x dims source).
struct AblationConfigResult {
  std::string heads;  // heads label: spec, plus the sweep's override ("synthetic:typical + disp_sigma=0.06")
  std::string overrides;  // every synthetic override applied, user's and sweep's ("" if none)
  Strategy strategy = Strategy::kDispHeatmap;
  DimsSource dims = DimsSource::kPredicted;
  EvalReport report;
  std::vector<std::string> categories;        // report order (sorted)
  std::vector<AblationMetrics> per_category;  // aligned with categories
  AblationMetrics mean;  // APs and means: the report's mean row; recall: mean over categories where defined

  // Per-category metrics, or nullptr if the category is not in the report.
  const AblationMetrics* Category(const std::string& name) const;
};

// The mean of the defined values (nullopt when none is).
std::optional<double> MeanOfDefined(const std::vector<std::optional<double>>& values);

// Evaluates one configuration's predictions (aligned with `gts`, frame order)
// with one Evaluator: its report, and the metrics per category and mean (recall
// from the report's gt_detected / gt_denominator). `records_out` (optional)
// receives the evaluation records. Heads, overrides, strategy and dims of the
// result are left for the caller to fill.
AblationConfigResult EvaluateConfig(const std::vector<FrameAnnotation>& gts,
                                    const std::vector<FramePrediction>& predictions, const EvalOptions& eval,
                                    RecordSet* records_out = nullptr);

// The line every table states: "Protocol P; heads H (head seed S); strategy;
// dims; scale; <data>" (data: e.g. "data seed 1, 20 frames per category").
// with_pipeline false leaves out strategy and dims (tables whose rows vary them).
std::string ProtocolLine(const EvalOptions& eval, const InferOptions& infer, const std::string& data,
                         bool with_pipeline = true);

}  // namespace cpsim
