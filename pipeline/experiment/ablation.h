// The ablation engine of `cpsim ablate` (docs/ablation.md): the paper's grids
// and the error-term sweeps on opened datasets, with the per-frame pipeline
// (pipeline/infer) and the streaming Evaluator (pipeline/eval). Rendering the
// suite and writing the folder are sim/jobs/ablate_job.h; the tables, plots and
// page are pipeline/report/ablation_report.h.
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
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/prediction.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/records.h"
#include "pipeline/experiment/ablation_metrics.h"
#include "pipeline/experiment/sweeps.h"
#include "pipeline/infer/dataset_infer.h"

namespace cpsim {

// InferOptions with heads synthetic:typical (the ablation's default heads).
InferOptions DefaultAblationInfer();

// Table III's dims sources, in the paper's row order: lifting, predicted, gt.
extern const std::vector<DimsSource> kTable3Dims;

// What RunAblation computes: the grids, the base configuration and the sweeps.
struct AblationOptions {
  std::filesystem::path data;                   // provenance: the dataset or suite read (empty = rendered)
  long long frames = 0;                         // at most this many frames per dataset (0 = all)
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
  int threads = 0;  // inference threads (and rendering, in a job); output does not depend on it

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
AblationResult RunAblation(const std::vector<DatasetIndex>& datasets, const AblationOptions& options,
                           std::ostream& log);

// Table III's columns for one configuration and metric: book, laptop, others,
// mean (nullopt where undefined; see the file comment).
std::array<std::optional<double>, 4> Table3Columns(const AblationConfigResult& r, AblationMetric m);

}  // namespace cpsim
