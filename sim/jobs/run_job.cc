#include "sim/jobs/run_job.h"

#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "pipeline/eval/evaluate_stored.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/experiment/ablation_metrics.h"
#include "pipeline/report/report_html.h"
#include "sim/jobs/suite.h"
#include "sim/scene/categories.h"
#include "sim/scene/scene_spec.h"

namespace fs = std::filesystem;

namespace cpsim {
namespace {

// A previous run folder (its marker says so) is replaced, with or without
// --force; a folder holding anything else is refused (PrepareOutputDir).
void PrepareRunDir(const fs::path& out, bool force) {
  PrepareOutputDir(out, force || OutputMarkerKind(out) == "run", false, "run");
}

}  // namespace

std::string RunCommandLine(const RunOptions& o) {
  const InferOptions& i = o.infer;
  std::string cmd = "cpsim run";
  if (!o.categories.empty()) cmd += " --categories " + Join(o.categories, ",");
  cmd += " --frames " + std::to_string(o.frames) + " --data-seed " + std::to_string(o.seed);
  cmd += " --heads " + i.heads.ToString();
  if (!i.head_options.synthetic_overrides.empty())
    cmd += " --synthetic '" + i.head_options.synthetic_overrides + "'";
  cmd += " --seed " + std::to_string(i.head_options.seed);
  cmd += " --strategy " + StrategyName(i.decode.strategy) + " --dims " + DimsSourceName(i.pose.dims_source) +
         " --scale " + ScaleMethodName(i.scale);
  if (i.scale == ScaleMethod::kHeight) cmd += " --height " + FormatNumber(i.known_height_m);
  if (i.scale == ScaleMethod::kGroundTruth) cmd += " --gt-scale " + GtScaleModeName(i.gt_scale);
  cmd += " --protocol " + ProtocolName(o.eval.protocol);
  return cmd;
}

std::vector<std::pair<std::string, std::string>> RunProvenance(const RunOptions& o,
                                                               const std::vector<std::string>& categories) {
  const InferOptions& i = o.infer;
  std::vector<std::pair<std::string, std::string>> p;
  p.emplace_back("cpsim", kCpsimVersion);
  p.emplace_back("command (equivalent)", RunCommandLine(o));
  p.emplace_back("protocol", ProtocolName(o.eval.protocol));
  p.emplace_back("suite", Join(categories, ", ") + " (built-in scenes)");
  p.emplace_back("frames", std::to_string(o.frames) + " per category, " +
                               std::to_string(o.frames * static_cast<long long>(categories.size())) +
                               " in all");
  p.emplace_back("data seed", std::to_string(o.seed));
  p.emplace_back("heads",
                 i.heads.ToString() + (i.head_options.synthetic_overrides.empty()
                                           ? std::string()
                                           : " with overrides " + i.head_options.synthetic_overrides));
  p.emplace_back("head seed", std::to_string(i.head_options.seed));
  p.emplace_back("network input", std::to_string(i.head_options.input_width) + "x" +
                                      std::to_string(i.head_options.input_height) + ", " +
                                      ResizeModeName(i.head_options.resize));
  p.emplace_back("decoding", StrategyName(i.decode.strategy) + ", K " + std::to_string(i.decode.top_k) +
                                 ", vertex threshold " + FormatNumber(i.decode.vertex_threshold) +
                                 ", keep threshold " + FormatNumber(i.decode.keep_threshold) +
                                 (i.decode.soft_nms ? ", soft-NMS" : ", no soft-NMS"));
  p.emplace_back("pose", "dims " + DimsSourceName(i.pose.dims_source) +
                             (i.pose.pnp.reference_post_checks ? ", reference post-checks" : ""));
  p.emplace_back("scale", ScaleMethodName(i.scale));
  p.emplace_back("evaluation",
                 "visibility > " + FormatNumber(o.eval.visibility_threshold) + ", symmetry " +
                     (o.eval.symmetry.enabled ? std::to_string(o.eval.symmetry.rotations) + " rotations"
                                              : std::string("off")) +
                     (o.eval.require_metric_scale ? ", metric scale required" : ""));
  p.emplace_back("files",
                 "run.json, data/, pred/, report/ (report.md, report.json, report.csv, records.jsonl)");
  return p;
}

RunResult RunMainJob(const RunOptions& o, std::ostream& log) {
  const std::vector<std::string> categories = o.categories.empty() ? DefaultSuite() : o.categories;
  std::vector<sim::SceneSpec> scenes;
  for (const auto& c : categories) scenes.push_back(sim::BuiltinScene(c));  // validates names first
  if (o.frames < 1 || o.frames > 100000)
    throw InputError("--frames", "", "frames per category in [1, 100000]");
  o.infer.Check();
  o.eval.Check();
  PrepareRunDir(o.out, o.force);
  OrderedJson marker;
  marker["format"] = "cpsim-run";
  marker["version"] = 1;
  marker["categories"] = categories;
  marker["frames"] = o.frames;
  marker["seed"] = o.seed;
  marker["infer"] = o.infer.ToJson();
  marker["protocol"] = ProtocolName(o.eval.protocol);
  WriteFileAtomic(o.out / "run.json", DumpJson(marker));

  RunResult result;
  const fs::path data = o.out / "data";
  // Images only where something reads them: onnx heads, --scale depth, or the
  // frames the HTML report shows (rendered after the evaluation picked them).
  const bool pictures = o.all_images || InferReadsImages(o.infer);
  auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < scenes.size(); ++i) {
    sim::RenderJobOptions r;
    r.images = pictures;
    r.out = data / categories[i];
    r.frames = o.frames;
    r.seed = o.seed;
    r.threads = o.threads;
    r.progress = o.progress;
    r.log = &log;
    r.label = "render " + categories[i];
    sim::RenderDataset(scenes[i], r);
  }
  WriteSuiteIndex(data, categories);
  result.render_seconds = SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  InferOptions infer = o.infer;
  infer.threads = o.threads;
  const fs::path pred = o.out / "pred";
  RunInference(data, pred, infer, /*force=*/true);
  result.infer_seconds = SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  const fs::path report_dir = o.out / "report";
  PrepareOutputDir(report_dir, true, false, "report");
  WriteAtomicWith(report_dir / "records.jsonl", [&](const fs::path& tmp) {
    std::ofstream records(tmp, std::ios::binary);
    result.report = EvaluateStoredPredictions(data, pred, o.eval, &records);
  });
  WriteReportFiles(report_dir, result.report);
  result.eval_seconds = SecondsSince(t0);

  if (o.html) {
    t0 = std::chrono::steady_clock::now();
    RecordSet records;
    ReadRecordsFile(report_dir / "records.jsonl", &records);
    if (!pictures) {
      RenderShownPictures(data, categories, scenes, o.frames, o.seed, records, o.threads);
      result.render_seconds += SecondsSince(t0);
      t0 = std::chrono::steady_clock::now();
    }
    const std::vector<DatasetIndex> datasets = OpenDatasets(data);
    const std::vector<FramePrediction> predictions = ReadPredictions(pred);
    const std::string data_line =
        "data seed " + std::to_string(o.seed) + ", " + std::to_string(o.frames) + " frames per category (" +
        std::to_string(o.frames * static_cast<long long>(categories.size())) + " frames)";
    WriteRunHtmlReport(report_dir / "index.html", result.report, records, datasets, predictions,
                       RunProvenance(o, categories), ProtocolLine(o.eval, o.infer, data_line));
    result.html_seconds = SecondsSince(t0);
  }
  return result;
}

}  // namespace cpsim
