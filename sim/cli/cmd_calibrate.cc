// cpsim calibrate (docs/calibration.md): fits the synthetic network's error
// model to a real network's heads on a dataset and writes a preset file.
#include <filesystem>
#include <iostream>
#include <memory>

#include "pipeline/calibrate/calibrate.h"
#include "pipeline/calibrate/calibrate_datasets.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"
#include "pipeline/heads/head_source.h"
#include "pipeline/heads/onnx_graph.h"
#include "pipeline/heads/tao_decoded.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

namespace {

struct CalibrateArgs {
  std::string data, out, report, report_json, description;
  long long frames = 0;
  std::string base = "typical";
  int rounds = 2;
  int repeats = 4;
  bool force = false;
  InferArgs infer;
};

void AddCalibrateOptions(CLI::App* app, CalibrateArgs* args) {
  app->add_option("--data", args->data, "Dataset or suite folder: the calibration frames")->required();
  app->add_option("--heads", args->infer.heads,
                  "The real network's heads: onnx:MODEL, npy:DIR (or synthetic:...)")
      ->required();
  app->add_option("--out", args->out, "Preset file to write (YAML, docs/formats.md)")->required();
  app->add_option("--report", args->report, "Also write the calibration report (Markdown) to this file");
  app->add_option("--report-json", args->report_json,
                  "Also write the calibration report as JSON to this file");
  app->add_option("--frames", args->frames, "Use the first N frames of each dataset (default all)")
      ->check(CLI::Range(0LL, 1000000LL));
  app->add_option("--input-size", args->infer.input_size,
                  "Network input size N or WxH the heads correspond to (as 'cpsim infer --input-size')");
  app->add_option("--resize", args->infer.resize, "Pre-processing: letterbox (CenterPose) or stretch")
      ->default_val(args->infer.resize);
  app->add_option("--synthetic", args->infer.synthetic,
                  "With synthetic heads: parameter overrides key=value,...");
  app->add_option("--seed", args->infer.seed, "With synthetic heads: their seed")
      ->default_val(args->infer.seed)
      ->check(NonNegativeInteger());
  app->add_option("--base", args->base,
                  "Preset whose values the parameters without samples keep: oracle, clean, typical, hard")
      ->default_val(args->base);
  app->add_option("--rounds", args->rounds,
                  "Simulation-based bias-correction rounds (0 = the closed-form fit)")
      ->default_val(args->rounds)
      ->check(CLI::Range(0, 10));
  app->add_option("--repeats", args->repeats, "Synthetic passes (seeds) per correction round")
      ->default_val(args->repeats)
      ->check(CLI::Range(1, 64));
  app->add_option("--description", args->description,
                  "The preset's description (default: what it was fitted on)");
  app->add_flag("--force", args->force, "Replace an existing --out that is a preset file");
  AddThreadsOption(app, &args->infer.threads);
}

// --out (and the reports): apart from the data; an existing --out only with
// --force, and only if it is a preset file.
void CheckCalibrateOutputs(const CalibrateArgs& a) {
  const fs::path data = a.data, out = a.out;
  std::vector<NamedPath> inputs = {{"--data", data}};
  CheckOutputApart({"--out", out}, inputs);
  if (!a.report.empty()) CheckOutputApart({"--report", a.report}, inputs);
  if (!a.report_json.empty()) CheckOutputApart({"--report-json", a.report_json}, inputs);
  std::error_code ec;
  if (fs::exists(out, ec)) {
    if (!a.force) {
      throw InputError("--out", DisplayPath(out),
                       "expected a new file (it exists; --force replaces a preset file)");
    }
    const std::string old = ReadFileBytes(out, kMaxSceneBytes, "a preset file");
    if (!LooksLikeSyntheticPresetFile(old)) {
      throw InputError("--out", DisplayPath(out),
                       "expected a preset file to replace (this file is not one; cpsim leaves it alone)");
    }
  }
}

// Heads that calibration can measure: a network's 7 dense maps.
void CheckCalibrateHeads(const InferOptions& io) {
  if (io.heads.kind == HeadSourceSpec::Kind::kOracle) {
    throw InputError("--heads", "'oracle'",
                     "expected a network's heads (onnx:MODEL, npy:DIR or synthetic), not the oracle");
  }
  if (io.heads.kind == HeadSourceSpec::Kind::kOnnx &&
      IsTaoDecodedLayout(OutputNames(ReadOnnxGraphInfo(io.heads.path)))) {
    // Its heads are rows, not the 7 maps that calibration measures (docs/heads.md).
    throw InputError("--heads", "'" + io.heads.ToString() + "'",
                     "expected a model with the 7 dense heads, not one in the decoded layout");
  }
}

int RunCalibrateCommand(const CalibrateArgs& a) {
  CheckCalibrateOutputs(a);
  const fs::path data = a.data, out = a.out;
  const InferOptions io = a.infer.ToOptions();
  CheckCalibrateHeads(io);
  CalibrationOptions co;
  co.base = a.base;
  co.refine_rounds = a.rounds;
  co.simulation_repeats = a.repeats;
  co.oracle = io.head_options.oracle;
  co.threads = a.infer.threads;
  co.Check();
  const std::unique_ptr<HeadSource> source = MakeHeadSource(io.heads, io.head_options);
  const DatasetCalibration calibration =
      CalibrateDatasets(OpenDatasets(data), DisplayPath(data), *source, a.frames, co);
  const CalibrationResult& r = calibration.result;
  std::string description = a.description;
  if (description.empty()) {
    description = "calibrated against " + io.heads.ToString() + " (input " +
                  std::to_string(io.head_options.input_width) + "x" +
                  std::to_string(io.head_options.input_height) + ") on " +
                  std::to_string(calibration.frames) + " frames of " + DisplayPath(data);
  }
  const std::string title = "Calibration of " + io.heads.ToString();
  const std::string md = CalibrationReportMarkdown(r, title);
  WriteFileAtomic(out, SyntheticPresetFileText(CalibrationPreset(r, description)));
  if (!a.report.empty()) WriteFileAtomic(a.report, md);
  if (!a.report_json.empty()) {
    WriteFileAtomic(a.report_json, CalibrationReportJson(r).dump(2) + "\n");
  }
  std::cout << md << "\ncpsim calibrate: wrote " << out.string() << (a.report.empty() ? "" : ", " + a.report)
            << (a.report_json.empty() ? "" : ", " + a.report_json) << "\n";
  return 0;
}

}  // namespace

void RegisterCalibrate(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<CalibrateArgs>();
  args->infer.heads = "";
  CLI::App* app = root.add_subcommand(
      "calibrate",
      "Fit the synthetic network's error model to a real network: measure its heads (onnx:MODEL, npy:DIR, or "
      "synthetic heads for a known-answer check) against the oracle targets of the same frames, term by "
      "term, "
      "fit every parameter with its standard error, correct the fit by simulation, and write a preset file "
      "for "
      "--heads synthetic:FILE plus a report of what the model cannot express (docs/calibration.md)");
  AddCalibrateOptions(app, args.get());
  commands.push_back({app, [args] { return RunCalibrateCommand(*args); }});
}

}  // namespace cpsim::cli
