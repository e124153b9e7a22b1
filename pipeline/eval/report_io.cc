#include "pipeline/eval/report_io.h"

#include <cstdio>
#include <sstream>

#include "pipeline/core/fs_util.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/text.h"

namespace cpsim {
namespace {

OrderedJson CategoryJson(const CategoryReport& c) {
  OrderedJson j;
  j["category"] = c.category;
  j["frames"] = {
      {"frames", c.frames.frames},           {"frames_counted", c.frames.frames_counted},
      {"gt_objects", c.frames.gt_objects},   {"gt_kept", c.frames.gt_kept},
      {"predictions", c.frames.predictions}, {"predictions_skipped", c.frames.predictions_skipped}};
  OrderedJson failures = OrderedJson::object();
  for (const auto& [k, v] : c.predictions.pose_failures) failures[k] = v;
  j["predictions"] = {{"evaluated", c.predictions.evaluated},
                      {"matched", c.predictions.matched},
                      {"unmatched", c.predictions.unmatched},
                      {"duplicates", c.predictions.duplicates},
                      {"shared_gt", c.predictions.shared_gt},
                      {"pose_failed", c.predictions.pose_failed},
                      {"invalid", c.predictions.invalid},
                      {"scale_failed", c.predictions.scale_failed},
                      {"pose_failures", failures}};
  j["gt_denominator"] = c.gt_denominator;
  j["headline"] = {{"ap_iou_50", ToJson(c.ApIou50())},
                   {"mean_error_2d", ToJson(c.MeanError2d())},
                   {"ap_azimuth_15", ToJson(c.ApAzimuth15())},
                   {"ap_elevation_10", ToJson(c.ApElevation10())}};
  j["mean_error_2d_all"] = ToJson(c.mean_error_2d_all);
  OrderedJson metrics;
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricResult& r = c.metrics[m];
    OrderedJson e;
    e["thresholds"] = r.thresholds;
    e["ap"] = r.ap ? OrderedJson(*r.ap) : OrderedJson(nullptr);
    e["mean"] = ToJson(r.mean);
    e["mean_count"] = r.mean_count;
    metrics[MetricName(static_cast<Metric>(m))] = e;
  }
  j["metrics"] = metrics;
  return j;
}

std::string Fixed(const std::optional<double>& v, int digits = 4) {
  if (!v) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, *v);
  return buf;
}

std::string Full(const std::optional<double>& v) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", *v);
  return buf;
}

std::string ProtocolDescription(Protocol p) {
  switch (p) {
    case Protocol::kCenterPose:
      return "CenterPose's evaluation of the Objectron metrics: nearest-GT matching (duplicates all count), "
             "unmatched predictions at worst values with confidence 0, AP over all predictions ranked by "
             "confidence";
    case Protocol::kObjectron:
      return "Objectron's eval.py: nearest-GT matching, AP accumulated in frame order (order-dependent), "
             "recall over every GT of a counted frame, 2D thresholds 0..20, no symmetry handling";
    case Protocol::kStrict:
      return "one-to-one matching greedy by confidence (each GT at most once, duplicates are false "
             "positives), AP over all predictions ranked by confidence";
  }
  return "";
}

}  // namespace

OrderedJson ReportToJson(const EvalReport& report) {
  OrderedJson j;
  j["format"] = "cpsim-eval-report";
  j["version"] = kReportVersion;
  j["protocol"] = ProtocolName(report.options.protocol);
  j["options"] = report.options.ToJson();
  j["frames"] = report.frames;
  OrderedJson cats = OrderedJson::array();
  for (const auto& c : report.categories) cats.push_back(CategoryJson(c));
  j["categories"] = cats;
  j["mean"] = CategoryJson(report.mean);
  return j;
}

std::string ApAboveOneNote(const EvalReport& report) {
  std::vector<const CategoryReport*> rows;
  for (const auto& c : report.categories) rows.push_back(&c);
  rows.push_back(&report.mean);
  // Whether an AP exceeds 1, and whether one does at a threshold that a worst value passes.
  bool any = false;
  bool at_worst_threshold = false;
  for (const CategoryReport* c : rows) {
    for (int mi = 0; mi < kNumMetrics; ++mi) {
      const MetricResult& mr = c->metrics[mi];
      if (!mr.ap) continue;
      const Metric m = static_cast<Metric>(mi);
      const double worst = report.options.WorstValue(m);
      const bool higher = MetricHigherIsBetter(m);
      for (int t = 0; t < kNumThresholds; ++t) {
        if (!((*mr.ap)[t] > 1.0)) continue;
        any = true;
        at_worst_threshold = at_worst_threshold || IsHit(worst, mr.thresholds[t], higher);
      }
    }
  }
  if (!any) return "";
  const PredictionCounts& p = report.mean.predictions;
  std::string note =
      "some AP values exceed 1: more predictions counted as hits than there are GT, which the "
      "reference's AP formula allows (recall above 1).";
  auto predictions = [](long long n, const char* what) {
    return std::to_string(n) + " " + what + (n == 1 ? " prediction" : " predictions");
  };
  if (p.shared_gt > 0) {
    note +=
        " " + predictions(p.shared_gt, "matched") +
        " landed on a GT already matched in its frame; nearest matching counts each as a true positive (the "
        "strict protocol counts them as false positives).";
  }
  if (at_worst_threshold && p.evaluated > p.matched) {
    note +=
        " At the thresholds that a worst value passes (IoU 0, each error metric's largest threshold) the " +
        predictions(p.evaluated - p.matched, "unmatched, duplicate, failed or invalid") +
        (p.evaluated - p.matched == 1 ? " counts" : " count") +
        " as hits with their worst values, under every protocol, as in the reference.";
  }
  return note;
}

std::string ReportToMarkdown(const EvalReport& report) {
  std::ostringstream os;
  const EvalOptions& o = report.options;
  os << "# cpsim evaluation report\n\n";
  os << "Protocol: **" << ProtocolName(o.protocol) << "** (" << ProtocolDescription(o.protocol)
     << "). Frames: " << report.frames
     << ". Options: see report.json; definitions in docs/evaluation.md.\n\n";
  std::vector<const CategoryReport*> rows;
  for (const auto& c : report.categories) rows.push_back(&c);
  rows.push_back(&report.mean);

  os << "## Table I layout\n\n";
  os << "| category | AP@0.5 3D IoU | mean 2D error | AP@15° azimuth | AP@10° elevation |\n";
  os << "|---|---|---|---|---|\n";
  for (const CategoryReport* c : rows) {
    os << "| " << c->category << " | " << Fixed(c->ApIou50()) << " | " << Fixed(c->MeanError2d()) << " | "
       << Fixed(c->ApAzimuth15()) << " | " << Fixed(c->ApElevation10()) << " |\n";
  }
  os << "\nMean 2D error over matched predictions (the reference's); over all evaluated predictions, "
        "worst values included:";
  for (const CategoryReport* c : rows) os << " " << c->category << " " << Fixed(c->mean_error_2d_all) << ";";
  os << "\n\n";

  const std::string above_one = ApAboveOneNote(report);
  if (!above_one.empty()) os << "**Note:** " << above_one << "\n\n";
  os << "## Further metrics (means over matched predictions with a measured value)\n\n";
  os << "| category | mean 3D IoU | mean azimuth err (°) | mean elevation err (°) | mean rel. dims error | "
        "AP@0.2 rel. dims | mean metric-scale error | AP@0.1 metric scale | mean ADD (m) | AP@0.1 m ADD | "
        "mean ADD-S (m) | AP@0.1 m ADD-S |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  // Bins: rel dims 0.2 = bin 4 of 0..1; metric scale and ADD 0.1 = bin 2 of 0..1
  // (with the default ranges; the thresholds are in report.json).
  for (const CategoryReport* c : rows) {
    os << "| " << c->category << " | " << Fixed(c->metrics[kMetricIou].mean) << " | "
       << Fixed(c->metrics[kMetricAzimuth].mean, 2) << " | " << Fixed(c->metrics[kMetricElevation].mean, 2)
       << " | " << Fixed(c->metrics[kMetricRelDims].mean) << " | " << Fixed(c->ApAt(kMetricRelDims, 4))
       << " | " << Fixed(c->metrics[kMetricScale].mean) << " | " << Fixed(c->ApAt(kMetricScale, 2)) << " | "
       << Fixed(c->metrics[kMetricAdd].mean) << " | " << Fixed(c->ApAt(kMetricAdd, 2)) << " | "
       << Fixed(c->metrics[kMetricAddS].mean) << " | " << Fixed(c->ApAt(kMetricAddS, 2)) << " |\n";
  }
  os << "\n## Counts\n\n";
  os << "| category | frames | counted | GT | GT kept | recall denominator | predictions | skipped | "
        "evaluated | "
        "matched | of which on an already matched GT | unmatched | duplicates (strict: FP) | pose failed | "
        "invalid | "
        "scale failed |\n";
  os << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const CategoryReport* c : rows) {
    const FrameCounts& f = c->frames;
    const PredictionCounts& p = c->predictions;
    os << "| " << c->category << " | " << f.frames << " | " << f.frames_counted << " | " << f.gt_objects
       << " | " << f.gt_kept << " | " << c->gt_denominator << " | " << f.predictions << " | "
       << f.predictions_skipped << " | " << p.evaluated << " | " << p.matched << " | " << p.shared_gt << " | "
       << p.unmatched << " | " << p.duplicates << " | " << p.pose_failed << " | " << p.invalid << " | "
       << p.scale_failed << " |\n";
  }
  os << "\nPose failures by status (all categories):";
  if (report.mean.predictions.pose_failures.empty()) os << " none";
  for (const auto& [k, v] : report.mean.predictions.pose_failures) os << " " << k << " " << v << ";";
  os << "\n\n## AP curves (mean row; 21 thresholds linspace(0, max, 21))\n\n";
  os << "| metric | max | AP at thresholds 0, max/20, ..., max |\n|---|---|---|\n";
  for (int m = 0; m < kNumMetrics; ++m) {
    const MetricResult& r = report.mean.metrics[m];
    os << "| " << MetricName(static_cast<Metric>(m)) << " | " << r.thresholds.back() << " | ";
    if (!r.ap) {
      os << "n/a";
    } else {
      for (int t = 0; t < kNumThresholds; ++t) os << (t ? " " : "") << Fixed((*r.ap)[t], 3);
    }
    os << " |\n";
  }
  return os.str();
}

std::string ReportToCsv(const EvalReport& report) {
  std::ostringstream os;
  os << "category,protocol,frames,frames_counted,gt_objects,gt_kept,gt_denominator,predictions,"
        "predictions_skipped,evaluated,matched,shared_gt,unmatched,duplicates,pose_failed,invalid,scale_"
        "failed,"
        "ap_iou_50,mean_error_2d,ap_azimuth_15,ap_elevation_10,mean_error_2d_all";
  for (int m = 0; m < kNumMetrics; ++m) {
    if (m != kMetricError2d)
      os << ",mean_" << MetricName(static_cast<Metric>(m));  // error_2d: in the headline
  }
  for (int m = 0; m < kNumMetrics; ++m) {
    for (int t = 0; t < kNumThresholds; ++t) {
      char buf[16];
      std::snprintf(buf, sizeof(buf), "_%02d", t);
      os << ",ap_" << MetricName(static_cast<Metric>(m)) << buf;
    }
  }
  os << "\n";
  std::vector<const CategoryReport*> rows;
  for (const auto& c : report.categories) rows.push_back(&c);
  rows.push_back(&report.mean);
  for (const CategoryReport* c : rows) {
    const FrameCounts& f = c->frames;
    const PredictionCounts& p = c->predictions;
    os << CsvField(c->category) << "," << ProtocolName(report.options.protocol) << "," << f.frames << ","
       << f.frames_counted << "," << f.gt_objects << "," << f.gt_kept << "," << c->gt_denominator << ","
       << f.predictions << "," << f.predictions_skipped << "," << p.evaluated << "," << p.matched << ","
       << p.shared_gt << "," << p.unmatched << "," << p.duplicates << "," << p.pose_failed << "," << p.invalid
       << "," << p.scale_failed << "," << Full(c->ApIou50()) << "," << Full(c->MeanError2d()) << ","
       << Full(c->ApAzimuth15()) << "," << Full(c->ApElevation10()) << "," << Full(c->mean_error_2d_all);
    for (int m = 0; m < kNumMetrics; ++m) {
      if (m != kMetricError2d) os << "," << Full(c->metrics[m].mean);
    }
    for (int m = 0; m < kNumMetrics; ++m) {
      for (int t = 0; t < kNumThresholds; ++t) os << "," << Full(c->ApAt(static_cast<Metric>(m), t));
    }
    os << "\n";
  }
  return os.str();
}

void WriteReportFiles(const std::filesystem::path& dir, const EvalReport& report, const std::string& stem) {
  WriteFileAtomic(dir / (stem + ".md"), ReportToMarkdown(report));
  WriteFileAtomic(dir / (stem + ".json"), DumpJson(ReportToJson(report)));
  WriteFileAtomic(dir / (stem + ".csv"), ReportToCsv(report));
}

}  // namespace cpsim
