// cpsim calibrate (docs/calibration.md): fits the synthetic network's error
// model to a real network's heads on a dataset and writes a preset file.
#include <filesystem>
#include <iostream>
#include <memory>

#include "pipeline/calibrate/calibrate.h"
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

void RegisterCalibrate(CLI::App& root, CommandList& commands) {
  struct Args {
    std::string data, out, report, report_json, description;
    long long frames = 0;
    std::string base = "typical";
    int rounds = 2;
    int repeats = 4;
    bool force = false;
    InferArgs infer;
  };
  auto args = std::make_shared<Args>();
  args->infer.heads = "";
  CLI::App* app = root.add_subcommand(
      "calibrate",
      "Fit the synthetic network's error model to a real network: measure its heads (onnx:MODEL, npy:DIR, or "
      "synthetic heads for a known-answer check) against the oracle targets of the same frames, term by "
      "term, "
      "fit every parameter with its standard error, correct the fit by simulation, and write a preset file "
      "for "
      "--heads synthetic:FILE plus a report of what the model cannot express (docs/calibration.md)");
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
  commands.push_back(
      {app, [args] {
         const fs::path data = args->data, out = args->out;
         std::vector<NamedPath> inputs = {{"--data", data}};
         CheckOutputApart({"--out", out}, inputs);
         if (!args->report.empty()) CheckOutputApart({"--report", args->report}, inputs);
         if (!args->report_json.empty()) CheckOutputApart({"--report-json", args->report_json}, inputs);
         std::error_code ec;
         if (fs::exists(out, ec)) {
           if (!args->force) {
             throw InputError("--out", DisplayPath(out),
                              "expected a new file (it exists; --force replaces a preset file)");
           }
           const std::string old = ReadFileBytes(out, kMaxSceneBytes, "a preset file");
           if (!LooksLikeSyntheticPresetFile(old)) {
             throw InputError(
                 "--out", DisplayPath(out),
                 "expected a preset file to replace (this file is not one; cpsim leaves it alone)");
           }
         }
         const InferOptions io = args->infer.ToOptions();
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
         CalibrationOptions co;
         co.base = args->base;
         co.refine_rounds = args->rounds;
         co.simulation_repeats = args->repeats;
         co.oracle = io.head_options.oracle;
         co.threads = args->infer.threads;
         co.Check();
         const std::unique_ptr<HeadSource> source = MakeHeadSource(io.heads, io.head_options);
         const std::vector<DatasetIndex> datasets = OpenDatasets(data);
         struct Ref {
           const DatasetIndex* ds;
           long long frame;
         };
         std::vector<Ref> refs;
         for (const auto& ds : datasets) {
           long long taken = 0;
           for (long long f : ds.frames) {
             if (args->frames > 0 && taken >= args->frames) break;
             refs.push_back({&ds, f});
             ++taken;
           }
         }
         if (refs.empty()) throw InputError(DisplayPath(data), "", "expected a dataset with frames");
         SyntheticNetworkOptions shape = SyntheticPreset(co.base);
         std::vector<FrameAnnotation> frames(refs.size());
         std::vector<LetterboxTransform> transforms(refs.size());
         std::vector<CalibrationSamples> samples(refs.size());
         ParallelFor(static_cast<long long>(refs.size()), co.threads, [&](long long n) {
           const size_t i = static_cast<size_t>(n);
           frames[i] = refs[i].ds->ReadFrame(refs[i].frame);
           HeadRequest req;
           req.annotation = &frames[i];
           req.dataset = refs[i].ds->manifest.scene;
           req.frame_index = refs[i].frame;
           cv::Mat image;
           if (source->NeedsImage()) {
             image = ReadFrameRgb(refs[i].ds->root, frames[i]);
             req.image_bgr = &image;
           }
           const Heads heads = source->Produce(req);
           transforms[i] = heads.transform;
           samples[i] = MeasureFrame(frames[i], heads, shape, co);
         });
         CalibrationSamples all;
         for (const auto& s : samples) all.Append(s);
         const CalibrationResult r = Calibrate(all, frames, transforms, co);
         std::string description = args->description;
         if (description.empty()) {
           description = "calibrated against " + io.heads.ToString() + " (input " +
                         std::to_string(io.head_options.input_width) + "x" +
                         std::to_string(io.head_options.input_height) + ") on " +
                         std::to_string(refs.size()) + " frames of " + DisplayPath(data);
         }
         const std::string title = "Calibration of " + io.heads.ToString();
         const std::string md = CalibrationReportMarkdown(r, title);
         WriteFileAtomic(out, SyntheticPresetFileText(CalibrationPreset(r, description)));
         if (!args->report.empty()) WriteFileAtomic(args->report, md);
         if (!args->report_json.empty()) {
           WriteFileAtomic(args->report_json, CalibrationReportJson(r).dump(2) + "\n");
         }
         std::cout << md << "\ncpsim calibrate: wrote " << out.string()
                   << (args->report.empty() ? "" : ", " + args->report)
                   << (args->report_json.empty() ? "" : ", " + args->report_json) << "\n";
         return 0;
       }});
}

}  // namespace cpsim::cli
