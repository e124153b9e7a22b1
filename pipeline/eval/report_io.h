// Writers of an EvalReport (docs/evaluation.md, "Report files"): Markdown for
// people, JSON and CSV for machines. Every output names its protocol. Undefined
// values (no GT, nothing matched) are "n/a" in Markdown, an empty field in CSV
// and null in JSON: never NaN, never a made-up 0.
//
// JSON ("cpsim-eval-report", version 1):
//   {"format", "version", "protocol", "options", "frames",
//    "categories": [CATEGORY...], "mean": CATEGORY}
//   CATEGORY = {"category", "frames": {FrameCounts}, "predictions": {PredictionCounts
//     with "pose_failures": {status: n}}, "gt_denominator",
//     "headline": {"ap_iou_50", "mean_error_2d", "ap_azimuth_15", "ap_elevation_10"},
//     "mean_error_2d_all",
//     "metrics": {METRIC_NAME: {"thresholds": [21], "ap": [21] | null, "mean", "mean_count"}}}
// CSV: a header line, then one row per category and a last row "mean"; columns
//   category, protocol, the counts, the headline (ap_iou_50, mean_error_2d,
//   ap_azimuth_15, ap_elevation_10), mean_error_2d_all, mean_<metric> for the other
//   metrics, then ap_<metric>_<bin> for bins 00..20 (thresholds in the JSON).
// Markdown: Table I layout, further metrics, counts, the mean AP curves, and a
//   note when an AP exceeds 1 (duplicates all counted).
#pragma once

#include <filesystem>
#include <string>

#include "pipeline/core/json_io.h"
#include "pipeline/eval/evaluator.h"

namespace cpsim {

inline constexpr int kReportVersion = 1;

OrderedJson ReportToJson(const EvalReport& report);
std::string ReportToMarkdown(const EvalReport& report);
std::string ReportToCsv(const EvalReport& report);
// Empty when no AP of the report exceeds 1; otherwise one sentence saying why
// it does here (docs/evaluation.md, "Average precision"): matches on an already
// matched GT under nearest matching (PredictionCounts::shared_gt), and/or
// predictions without a measured value, whose worst values are hits at the
// thresholds that admit them (IoU 0, each error metric's largest threshold)
// under every protocol. Used by the Markdown and HTML reports.
std::string ApAboveOneNote(const EvalReport& report);

// Writes <dir>/<stem>.md, .json and .csv atomically (dir created).
void WriteReportFiles(const std::filesystem::path& dir, const EvalReport& report,
                      const std::string& stem = "report");

}  // namespace cpsim
