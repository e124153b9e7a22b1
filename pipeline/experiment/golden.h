// Regression against a golden file (docs/report.md, "Golden files"): the
// metrics of named pipeline configurations on a fixed suite, compared with
// stored values within per-metric tolerances. `cpsim regress` renders the suite
// and measures (sim/jobs/regress_job.h); the file format, the measurement on
// opened datasets and the comparison are here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/json_io.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/experiment/ablation_metrics.h"
#include "pipeline/infer/dataset_infer.h"

namespace cpsim {

//
//
// Golden file ("cpsim-regression-golden", version 1):
//   {"format", "version", "description",
//    "suite": {"categories": [...], "frames": N, "seed": S, "samples_per_pixel": P}
//             or {"data": "DIR"} (relative to the golden file's folder, or absolute),
//    "protocol": "centerpose" | "objectron" | "strict",
//    "tolerances": {METRIC: absolute tolerance, ..., "evaluated": n, "matched": n},
//    "configs": [{"name", "heads", "synthetic", "head_seed", "strategy", "dims", "scale",
//                 "input_size": [w, h], "resize",
//                 "metrics": {CATEGORY or "mean": {METRIC: value or null, "evaluated", "matched"}}}]}
// METRIC = every AblationMetricName. A value matches iff both are null, or both
// are numbers with |got - golden| <= tolerance.

struct GoldenConfig {
  std::string name;
  InferOptions infer;   // heads, synthetic overrides, head seed, strategy, dims, scale, input size, resize
  OrderedJson metrics;  // {category: {metric: value|null, "evaluated", "matched"}}; null if not yet made
};

struct GoldenFile {
  std::string description;
  // Suite: rendered from the built-in scenes, or a given dataset/suite.
  std::vector<std::string> categories;
  long long frames = 3;
  std::uint64_t seed = 1;
  int samples_per_pixel = 1;
  std::string data;  // non-empty: use this folder (relative to the golden file's folder) instead of rendering
  Protocol protocol = Protocol::kCenterPose;
  std::vector<std::pair<std::string, double>> tolerances;  // metric (or "evaluated", "matched") -> tolerance
  std::vector<GoldenConfig> configs;

  double Tolerance(const std::string& metric) const;  // CPSIM_CHECKs that it is listed
};

// Default tolerances: AP 1e-3, mean 2D error 1e-4, mean IoU 1e-3, rel-dims 1e-3,
// recall 1e-3, counts 0 (docs/report.md explains the choice).
std::vector<std::pair<std::string, double>> DefaultGoldenTolerances();

GoldenFile ReadGoldenFile(const std::filesystem::path& file);  // strict: InputError naming file and key
OrderedJson GoldenToJson(const GoldenFile& g);

struct RegressionMismatch {
  std::string config, metric, category;
  std::string golden, got;  // formatted values ("null" when undefined, "missing" when absent)
  double tolerance = 0.0;
};

struct RegressionResult {
  long long compared = 0;                      // values compared
  std::vector<RegressionMismatch> mismatches;  // outside tolerance, or missing
  GoldenFile measured;                         // the golden file with the metrics just measured

  bool ok() const { return mismatches.empty(); }
  // A readable table: | config | metric | category | golden | got | tolerance |.
  std::string DiffTable() const;
};
// The metrics of every config of `golden` on `datasets` (the golden's suite,
// opened), each config's base configuration alone; one line per config to `log`.
// The result is `golden` with those metrics.
GoldenFile MeasureGoldenConfigs(const GoldenFile& golden, const std::vector<DatasetIndex>& datasets,
                                int threads, std::ostream& log);
// Compares measured metrics (MeasureGoldenConfigs of the same file) with the
// golden ones: every (config, category, metric) of either side; a category or
// config present on one side only is a mismatch ("missing").
RegressionResult CompareGolden(const GoldenFile& golden, const GoldenFile& measured);

}  // namespace cpsim
