// `cpsim run`, the main job: render the default suite, run the pipeline,
// evaluate, print the Table I layout and write the report (docs/report.md):
//   OUT/run.json                      what was run (marker: a later run may replace the folder)
//   OUT/data/<category>/, suite.json  the rendered suite (docs/formats.md)
//   OUT/pred/                         predictions (meta.json, predictions.jsonl)
//   OUT/report/report.{md,json,csv}   the evaluation report (docs/evaluation.md)
//   OUT/report/records.jsonl          per-prediction records
//   OUT/report/index.html             the self-contained HTML report (report_html.h)
// Every file is a function of the options (no timings, no absolute paths): the
// same command gives the same bytes whatever the thread count.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/version.h"
#include "pipeline/eval/eval_options.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/records.h"
#include "pipeline/infer/dataset_infer.h"
#include "sim/dataset/render_job.h"
#include "sim/jobs/suite.h"

namespace cpsim {

struct RunOptions {
  std::filesystem::path out = "cpsim-out";  // run folder: data/, pred/, report/
  std::vector<std::string> categories;      // empty = all 10 built-in scenes
  long long frames = 20;                    // frames per category, [1, 100000]
  std::uint64_t seed = 1;                   // dataset seed (all categories)
  InferOptions infer;                       // heads, strategy, dims, scale
  EvalOptions eval;                         // protocol
  int threads = 0;                          // rendering and inference threads
  bool force = false;                       // replace a non-empty folder that is not a cpsim run
  sim::ProgressMode progress = sim::ProgressMode::kAuto;
  bool html = true;  // write report/index.html
  // Render the images of every frame. By default, unless inference reads
  // them (InferReadsImages), only the frames the HTML report shows get
  // images; the others are their annotations alone (docs/formats.md, "Frames
  // without images"), and `cpsim render --resume` adds their images.
  bool all_images = false;
};

// The equivalent command line of `o` (for the report's provenance).
std::string RunCommandLine(const RunOptions& o);
// Provenance rows of the HTML report: version, command, suite, heads, decoder,
// pose, scale and evaluation settings.
std::vector<std::pair<std::string, std::string>> RunProvenance(const RunOptions& o,
                                                               const std::vector<std::string>& categories);

struct RunResult {
  EvalReport report;
  double render_seconds = 0.0;
  double infer_seconds = 0.0;
  double eval_seconds = 0.0;
  double html_seconds = 0.0;  // writing report/index.html (0 without html)
};

RunResult RunMainJob(const RunOptions& options, std::ostream& log);

}  // namespace cpsim
