// `cpsim ablate` (docs/ablation.md) and `cpsim regress` (docs/report.md): the
// paper's ablation grids and regression checks against a golden file, run on a
// rendered (or given) dataset or suite with the pipeline stages of infer_job.h
// and the streaming Evaluator (pipeline/eval).
//
// Grids (CenterPose, Lin et al. ICRA 2022):
//  - Table II: the 5 decoding strategies (decoder.h: displacement, heatmap,
//    distance, sampling, disp_heatmap) with the base dims source, per category;
//  - Table III: keypoint lifting, predicted dims, ground-truth dims (pose_solver.h
//    DimsSource) with the base strategy, per category and in the paper's columns
//    book / laptop / others / mean (others = the mean over the categories present
//    that are neither book nor laptop; mean = over all categories present);
//  - sweeps: one synthetic-network error term (synthetic_network.h, a parameter
//    key) at several levels over the base heads, every other term unchanged,
//    for the series where the term matters (all strategies, the three dims
//    sources, or the base configuration alone).
// Every configuration is evaluated with the same EvalOptions; a metric that is
// undefined (no GT, nothing matched) stays undefined (nullopt, "n/a", null,
// an empty CSV field), never a made-up 0.
//
// Work sharing: heads are produced once per frame and heads variant (the base
// heads or one sweep level) and decoded by every strategy / dims source that
// uses them; identical configurations (same canonical heads parameters,
// strategy, dims) are computed once and reused by every grid that lists them.
//
// Determinism: every frame writes only its own outputs and configurations are
// evaluated in dataset and frame order, so results and every written file are
// byte-identical for any thread count. Files contain no timings and no absolute
// output paths.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/prediction.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/records.h"
#include "sim/cli/infer_job.h"
#include "sim/dataset/render_job.h"

namespace cpsim::cli {

// ---------------------------------------------------------------------------
// Metrics of one configuration and category.

// The metrics every ablation table, sweep and golden file uses. Definitions:
// the EvalReport's (docs/evaluation.md) except kRecall.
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

// ---------------------------------------------------------------------------
// Sweeps.

// Which curves a sweep draws.
enum class SweepSeries {
  kStrategies,  // every strategy of AblateOptions::strategies, base dims
  kDims,        // lifting, predicted, gt with the base strategy
  kBase,        // the base strategy and dims only
};
std::string SweepSeriesName(SweepSeries s);  // "strategies", "dims", "base"

struct SweepSpec {
  std::string term;            // a SyntheticNetworkOptions key (SyntheticParameterNames())
  std::vector<double> levels;  // parameter values, each in the key's range (checked when applied)
  SweepSeries series = SweepSeries::kStrategies;
  // The second metric plotted next to AP@0.5 (the one the term should move most).
  AblationMetric watch = AblationMetric::kMeanError2d;
  std::string what;  // one line: what the term models and what it should move
};

// The default sweeps: one per error term of the synthetic network (centre
// misses, confidence, centre position, box size, displacement, vertex position,
// vertex dropout, relative dims, yaw flips, false positives, background noise),
// levels from 0 past the "hard" preset; docs/ablation.md lists them.
const std::vector<SweepSpec>& DefaultSweeps();
// The default sweep of `term`, or nullptr.
const SweepSpec* FindDefaultSweep(const std::string& term);
// The default sweep of `spec.term` centred on `centre` (a calibrated value, say):
// levels 0, c/2, c, 3c/2, 2c clipped to the key's range, duplicates dropped;
// the spec unchanged when c is 0. `what` says it is centred.
SweepSpec CentredSweep(const SweepSpec& spec, double centre);
// "TERM=V1,V2,..." (levels ascending, at least 2): a sweep of TERM with those
// levels (series and watch metric of the default sweep of TERM, else
// strategies / mean 2D error). Throws InputError(source, ...) for an unknown
// key, unparsable or non-increasing levels.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& source = "--sweep");

// ---------------------------------------------------------------------------
// The ablation.

// InferOptions with heads synthetic:typical (the ablation's default heads).
InferOptions DefaultAblationInfer();

struct AblateOptions {
  std::filesystem::path out = "cpsim-ablate";  // folder: data/ (if rendered), tables, plots/, report/
  std::filesystem::path data;                  // dataset or suite to reuse; empty = render one
  std::vector<std::string> categories;         // render: scenes (empty = all 10); --data: keep only these
  long long frames = 0;                        // per category; 0 = 20 when rendering, all with --data
  std::uint64_t seed = 1;                      // seed of the rendered suite (as `cpsim run --data-seed`)
  int samples_per_pixel = 0;                   // render: override the scenes' samples per pixel (0 = keep);
                              // synthetic and oracle heads read no pixels, so metrics do not change
  InferOptions infer = DefaultAblationInfer();  // base configuration: heads (default synthetic:typical),
                                                // strategy, dims, scale, decoder
  EvalOptions eval;                             // protocol of every table
  bool table2 = true;                           // run the Table II grid
  bool table3 = true;                           // run the Table III grid
  bool sweeps = true;                           // run the sweeps (synthetic or oracle heads only)
  std::vector<Strategy> strategies = {Strategy::kDisplacement, Strategy::kHeatmap, Strategy::kDistance,
                                      Strategy::kSampling,
                                      Strategy::kDispHeatmap};  // Table II and sweep series
  std::vector<SweepSpec> sweep_specs = DefaultSweeps();         // sweeps to run
  int threads = 0;     // rendering and inference threads; output does not depend on it
  bool force = false;  // replace a non-empty --out that is not an ablation folder
  sim::ProgressMode progress = sim::ProgressMode::kAuto;  // rendering progress
  bool html = true;                                       // write report/index.html
  bool all_images = false;  // render: every frame's images (default: only those index.html shows, unless the
                            // heads read pixels)

  // Throws InputError naming the option ("--frames", "--strategies", ...).
  void Check() const;
};

struct AblationSweep {
  SweepSpec spec;
  std::vector<std::string> series;                      // curve names (strategy or dims source names)
  std::vector<std::vector<AblationConfigResult>> runs;  // [level][series]
};

struct AblationResult {
  // What every table states: protocol, heads, seeds, frames (one line), and the
  // full provenance (data, options) for the JSON.
  std::string protocol_line;
  OrderedJson provenance;
  std::vector<std::string> categories;  // of the data, sorted
  std::vector<AblationConfigResult>
      table2;  // per strategy (AblateOptions::strategies order); empty if not run
  std::vector<AblationConfigResult> table3;  // lifting, predicted, gt; empty if not run
  std::vector<AblationSweep> sweeps;         // empty if not run
  std::string sweeps_note;                   // why sweeps were not run (empty if they were or were not asked)
  AblationConfigResult base;                 // the base configuration (AblateOptions::infer)
  RecordSet base_records;                    // its evaluation records (contact sheet)
  std::vector<FramePrediction> base_predictions;  // its predictions, dataset and frame order
  long long heads_variants = 0;                   // distinct heads variants run
  long long configurations = 0;                   // distinct configurations evaluated
};

// Runs the grids on `datasets` (already opened; frames as listed). `log` gets
// one progress line per heads variant. Throws InputError for bad options or data.
AblationResult RunAblation(const std::vector<DatasetIndex>& datasets, const AblateOptions& options,
                           std::ostream& log);

// Writers (deterministic; docs/ablation.md "Files"). A table holding an AP
// above 1 (duplicates under nearest matching, docs/evaluation.md) says so in
// its note, in the Markdown and the HTML page.
std::string AblationToMarkdown(const AblationResult& r);
OrderedJson AblationToJson(const AblationResult& r);  // "cpsim-ablation", version 1
std::string Table2Csv(const AblationResult& r);       // one row per strategy x category (and mean)
std::string Table3Csv(
    const AblationResult& r);  // one row per dims source x category (and book/laptop/others/mean)
std::string SweepsCsv(const AblationResult& r);  // one row per term x level x series x category (and mean)
// Two panels: AP@0.5 and the sweep's watch metric (mean row) against the level, one curve per series
// (legend: the series name; the base series by its strategy, or "base" when its dims are not predicted).
// Text is ASCII ("deg" for the degree sign: OpenCV's fonts have no other glyphs).
cv::Mat RenderSweepPlot(const AblationSweep& sweep);

// Table III's columns for one configuration and metric: book, laptop, others,
// mean (nullopt where undefined; see the file comment).
std::array<std::optional<double>, 4> Table3Columns(const AblationConfigResult& r, AblationMetric m);

// Renders frames 0..frames-1 of the built-in scenes `categories` with `seed`
// into dir/<category>/ and writes dir/suite.json (what `cpsim run` renders);
// samples_per_pixel > 0 overrides the scenes' own. Progress lines go to `log`.
// images false: the frames are their annotations alone (no image files;
// sim::RenderJobOptions::images).
void RenderBuiltinSuite(const std::vector<std::string>& categories, long long frames, std::uint64_t seed,
                        int samples_per_pixel, int threads, sim::ProgressMode progress,
                        const std::filesystem::path& dir, std::ostream& log, bool images = true);
// The scenes RenderBuiltinSuite renders.
std::vector<sim::SceneSpec> BuiltinSuiteScenes(const std::vector<std::string>& categories,
                                               int samples_per_pixel);

struct AblateJobResult {
  AblationResult ablation;
  double render_seconds = 0.0;  // 0 with --data
  double ablate_seconds = 0.0;
};

// The whole `cpsim ablate`: render (or open --data), RunAblation, and write into
// options.out: ablate.json (marker), ablation.md / ablation.json / table2.csv /
// table3.csv / sweeps.csv, plots/sweep_<term>.png, report/ (the base
// configuration's report.{md,json,csv} and index.html).
AblateJobResult RunAblateJob(const AblateOptions& options, std::ostream& log);

// ---------------------------------------------------------------------------
// Regression against a golden file (docs/report.md, "Golden files").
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

struct RegressOptions {
  std::filesystem::path golden;  // golden file
  std::filesystem::path data;    // use this dataset/suite instead of the golden's suite (empty: golden's)
  std::filesystem::path work;  // where the suite is rendered (empty: a temporary folder, removed afterwards)
  int threads = 0;             // output does not depend on it

  void Check() const;
};

// Compares measured metrics (MeasureGolden of the same file) with the golden
// ones: every (config, category, metric) of either side; a category or config
// present on one side only is a mismatch ("missing").
RegressionResult CompareGolden(const GoldenFile& golden, const GoldenFile& measured);
// Renders (or opens) the golden's suite, runs every config, and compares with
// the golden metrics. A config without metrics is an InputError (run --update).
RegressionResult RunRegression(const GoldenFile& golden, const RegressOptions& options, std::ostream& log);
// Measures the metrics of `golden` (same suite and configs) without comparing.
GoldenFile MeasureGolden(const GoldenFile& golden, const RegressOptions& options, std::ostream& log);

}  // namespace cpsim::cli
