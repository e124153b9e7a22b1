#include "pipeline/experiment/ablation_metrics.h"

#include <utility>

#include "pipeline/core/error.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/text.h"

namespace cpsim {

const char* AblationMetricName(AblationMetric m) {
  switch (m) {
    case AblationMetric::kApIou50:
      return "ap_iou_50";
    case AblationMetric::kMeanError2d:
      return "mean_error_2d";
    case AblationMetric::kApAzimuth15:
      return "ap_azimuth_15";
    case AblationMetric::kApElevation10:
      return "ap_elevation_10";
    case AblationMetric::kMeanIou:
      return "mean_iou";
    case AblationMetric::kMeanRelDimsError:
      return "mean_rel_dims_error";
    case AblationMetric::kRecall:
      return "recall";
  }
  return "?";
}

const char* AblationMetricLabel(AblationMetric m) {
  switch (m) {
    case AblationMetric::kApIou50:
      return "AP@0.5 3D IoU";
    case AblationMetric::kMeanError2d:
      return "mean 2D error";
    case AblationMetric::kApAzimuth15:
      return "AP@15° azimuth";
    case AblationMetric::kApElevation10:
      return "AP@10° elevation";
    case AblationMetric::kMeanIou:
      return "mean 3D IoU";
    case AblationMetric::kMeanRelDimsError:
      return "mean rel. dims error";
    case AblationMetric::kRecall:
      return "recall";
  }
  return "?";
}

AblationMetric ParseAblationMetric(const std::string& name, const std::string& source,
                                   const std::string& key) {
  for (AblationMetric m : kAllAblationMetrics) {
    if (name == AblationMetricName(m)) return m;
  }
  std::vector<std::string> names;
  for (AblationMetric m : kAllAblationMetrics) names.emplace_back(AblationMetricName(m));
  throw InputError(source, key, "one of " + Join(names, ", ") + ", got '" + name + "'");
}

const AblationMetrics* AblationConfigResult::Category(const std::string& name) const {
  for (size_t i = 0; i < categories.size(); ++i) {
    if (categories[i] == name) return &per_category[i];
  }
  return nullptr;
}

std::optional<double> MeanOfDefined(const std::vector<std::optional<double>>& values) {
  double sum = 0.0;
  int n = 0;
  for (const auto& v : values) {
    if (v) {
      sum += *v;
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

namespace {

AblationMetrics MetricsOf(const CategoryReport& c, std::optional<double> recall) {
  AblationMetrics m;
  m.values[static_cast<size_t>(AblationMetric::kApIou50)] = c.ApIou50();
  m.values[static_cast<size_t>(AblationMetric::kMeanError2d)] = c.MeanError2d();
  m.values[static_cast<size_t>(AblationMetric::kApAzimuth15)] = c.ApAzimuth15();
  m.values[static_cast<size_t>(AblationMetric::kApElevation10)] = c.ApElevation10();
  m.values[static_cast<size_t>(AblationMetric::kMeanIou)] = c.metrics[kMetricIou].mean;
  m.values[static_cast<size_t>(AblationMetric::kMeanRelDimsError)] = c.metrics[kMetricRelDims].mean;
  m.values[static_cast<size_t>(AblationMetric::kRecall)] = recall;
  m.gt = c.gt_denominator;
  m.evaluated = c.predictions.evaluated;
  m.matched = c.predictions.matched;
  m.pose_failed = c.predictions.pose_failed;
  return m;
}

}  // namespace

// Evaluates one configuration's predictions (frame order) against the ground truth.
AblationConfigResult EvaluateConfig(const std::vector<FrameAnnotation>& gts,
                                    const std::vector<FramePrediction>& predictions, const EvalOptions& eval,
                                    RecordSet* records_out) {
  Evaluator ev(eval);
  for (size_t n = 0; n < gts.size(); ++n) ev.AddFrame(gts[n], predictions[n]);
  AblationConfigResult r;
  r.report = ev.Finish();
  if (records_out != nullptr) *records_out = ev.records();
  std::vector<std::optional<double>> recalls;
  for (const CategoryReport& c : r.report.categories) {
    const std::optional<double> recall = c.Recall();
    recalls.push_back(recall);
    r.categories.push_back(c.category);
    r.per_category.push_back(MetricsOf(c, recall));
  }
  r.mean = MetricsOf(r.report.mean, MeanOfDefined(recalls));
  return r;
}

std::string ProtocolLine(const EvalOptions& eval, const InferOptions& infer, const std::string& data,
                         bool with_pipeline) {
  std::string heads = infer.heads.ToString();
  if (!infer.head_options.synthetic_overrides.empty())
    heads += " [" + infer.head_options.synthetic_overrides + "]";
  std::string line = "Protocol " + ProtocolName(eval.protocol) + "; heads " + heads + " (head seed " +
                     std::to_string(infer.head_options.seed) + ")";
  if (with_pipeline) {
    line += "; strategy " + StrategyName(infer.decode.strategy) + "; dims " +
            DimsSourceName(infer.pose.dims_source);
  }
  line += "; scale " + ScaleMethodName(infer.scale);
  if (!data.empty()) line += "; " + data;
  return line;
}

}  // namespace cpsim
