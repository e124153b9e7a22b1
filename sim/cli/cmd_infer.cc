// cpsim infer / eval.
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/decode/tao_rows.h"
#include "pipeline/eval/evaluate_stored.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/heads/onnx_graph.h"
#include "pipeline/heads/tao_decoded.h"
#include "pipeline/infer/dataset_infer.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"
#include "sim/cli/shard_option.h"

namespace cpsim::cli {
namespace {

// "512" or "640x384": the network input size.
void ParseInputSize(const std::string& text, int* w, int* h) {
  const auto x = text.find('x');
  try {
    size_t used = 0;
    if (x == std::string::npos) {
      *w = *h = std::stoi(text, &used);
      if (used != text.size()) throw std::invalid_argument("");
    } else {
      *w = std::stoi(text.substr(0, x), &used);
      if (used != x) throw std::invalid_argument("");
      const std::string hs = text.substr(x + 1);
      *h = std::stoi(hs, &used);
      if (used != hs.size()) throw std::invalid_argument("");
    }
  } catch (const std::exception&) {
    throw InputError("--input-size", "",
                     "a network input size N or WxH (multiples of 32), got '" + text + "'");
  }
}

}  // namespace

InferOptions InferArgs::ToOptions() const {
  InferOptions o;
  o.heads = ParseHeadSourceSpec(heads);
  // --input-size absent: 512, except for an ONNX model, which runs at the size
  // it declares (and needs the option when that size is dynamic).
  std::optional<NetworkInputSize> given;
  if (!input_size.empty()) {
    given.emplace();
    ParseInputSize(input_size, &given->width, &given->height);
  }
  NetworkInputSize size = given.value_or(NetworkInputSize{kCenterPoseInputSize, kCenterPoseInputSize});
  bool decoded_layout = false;  // TAO's decoded outputs: no dense heads (docs/heads.md)
  if (o.heads.kind == HeadSourceSpec::Kind::kOnnx) {
    const OnnxGraphInfo graph = ReadOnnxGraphInfo(o.heads.path);
    size = ResolveOnnxInputSize(graph, o.heads.path, given, "--input-size");
    decoded_layout = IsTaoDecodedLayout(OutputNames(graph));
  }
  o.head_options.input_width = size.width;
  o.head_options.input_height = size.height;
  o.head_options.resize = ParseResizeMode(resize, "--resize", "");
  o.head_options.synthetic_overrides = synthetic;
  o.head_options.seed = seed;
  o.head_options.oracle.reference_truncation = reference_truncation;
  o.decode.strategy = ParseStrategy(strategy);
  if (decoded_layout && !StrategyRunsOnDecodedRows(o.decode.strategy)) {
    throw InputError(
        "--strategy", "",
        "expected displacement, disp_heatmap, heatmap or distance with " + o.heads.path.string() +
            ", a model in the decoded layout (bboxes, scores, kps, ...: no dense vertex heatmaps for " +
            strategy + ")");
  }
  if (decoded_layout && !dump_heads.empty()) {
    throw InputError("--dump-heads", "",
                     "expected no --dump-heads with " + o.heads.path.string() +
                         ", a model in the decoded layout (it outputs detections, not the 7 heads)");
  }
  o.decode.top_k = k;
  o.decode.vertex_threshold = vertex_threshold;
  o.decode.keep_threshold = keep_threshold;
  if (mean_box == "reference") {
    o.decode.mean_box_rule = MeanBoxRule::kReferenceAbsolute;
  } else if (mean_box == "relative") {
    o.decode.mean_box_rule = MeanBoxRule::kRelative;
  } else {
    throw InputError("--mean-box", "", "reference or relative, got '" + mean_box + "'");
  }
  o.decode.emulate_torch_bool_mask_bug = torch_bool_bug;
  o.decode.soft_nms = !no_soft_nms;
  o.decode.samples_per_vertex = samples_per_vertex;
  o.decode.sampling_seed = seed;
  o.pose.dims_source = ParseDimsSource(dims, "--dims", "");
  o.pose.pnp.reference_post_checks = post_checks;
  o.scale = ParseScaleMethod(scale);
  o.known_height_m = height;
  if (gt_scale == "gt_height") {
    o.gt_scale = GtScaleMode::kHeight;
  } else if (gt_scale == "gt_centre_depth") {
    o.gt_scale = GtScaleMode::kCentreDepth;
  } else {
    throw InputError("--gt-scale", "", "gt_height or gt_centre_depth, got '" + gt_scale + "'");
  }
  o.dump_heads = dump_heads;
  o.threads = threads;
  o.Check();
  return o;
}

void AddInferOptions(CLI::App* app, InferArgs* a, bool with_dump) {
  app->add_option("--heads", a->heads,
                  "Head source: oracle (exact training targets), synthetic[:PRESET] (the seeded error model; "
                  "presets oracle, clean, typical, hard), npy:DIR (heads saved by your network), onnx:MODEL "
                  "(your exported CenterPose model run with OpenCV dnn)")
      ->default_val(a->heads);
  app->add_option(
         "--strategy", a->strategy,
         "Decoding strategy (paper Table II): displacement, heatmap, distance, sampling, disp_heatmap")
      ->default_val(a->strategy);
  app->add_option("--dims", a->dims,
                  "Relative dims for PnP: predicted (scale head), gt (oracle ablation), lifting (no dims: "
                  "MobilePose keypoint lifting)")
      ->default_val(a->dims);
  app->add_option("--scale", a->scale,
                  "Metric scale recovery: plane (ground plane, Objectron), height (--height), depth (the "
                  "dataset's depth image), gt (oracle), none (unit-height box)")
      ->default_val(a->scale);
  app->add_option("--height", a->height, "Known object height in metres for --scale height, in [1e-4, 1e4]")
      ->check(CLI::Range(1e-4, 1e4));
  app->add_option("--gt-scale", a->gt_scale,
                  "With --scale gt: gt_height (true height) or gt_centre_depth (true centre depth)")
      ->default_val(a->gt_scale);
  app->add_option(
      "--input-size", a->input_size,
      "Network input size N or WxH, multiples of 32 (grid = input/4); default 512, and for onnx:MODEL "
      "the size the model declares (required when its height or width is dynamic)");
  app->add_option("--resize", a->resize, "Pre-processing: letterbox (CenterPose) or stretch")
      ->default_val(a->resize);
  app->add_option("--synthetic", a->synthetic,
                  "Synthetic-network parameter overrides key=value,... (docs/synthetic-network.md)");
  app->add_option("--seed", a->seed, "Seed of the synthetic network and of the Sampling strategy")
      ->default_val(0)
      ->check(NonNegativeInteger());
  app->add_flag("--reference-truncation", a->reference_truncation,
                "Oracle: truncate keypoints to integers as CenterPose's training targets do (hp_offset = 0)");
  app->add_option("--k", a->k, "Centre peaks kept (top K)")->default_val(a->k)->check(CLI::Range(1, 10000));
  app->add_option("--vertex-threshold", a->vertex_threshold, "A vertex peak is valid iff its score > this")
      ->default_val(a->vertex_threshold);
  app->add_option("--keep-threshold", a->keep_threshold, "Detections kept iff score > this before soft-NMS")
      ->default_val(a->keep_threshold);
  app->add_option(
         "--mean-box", a->mean_box,
         "Disp.+Heatmap box filter: reference (0.8/1.2 times absolute coordinates, as CenterPose) or "
         "relative (a margin of the box size)")
      ->default_val(a->mean_box);
  app->add_flag("--torch-bool-bug", a->torch_bool_bug,
                "Reproduce CenterPose's PyTorch>=1.2 mask bug (Disp.+Heatmap silently becomes Displacement)");
  app->add_flag("--no-soft-nms", a->no_soft_nms, "Disable the Gaussian soft-NMS");
  app->add_option("--samples-per-vertex", a->samples_per_vertex, "Sampling strategy: samples per vertex")
      ->default_val(a->samples_per_vertex);
  app->add_flag("--post-checks", a->post_checks, "Apply CenterPose's reference post-checks to PnP poses");
  if (with_dump) {
    app->add_option(
        "--dump-heads", a->dump_heads,
        "Also write every frame's heads as .npy into DIR/<dataset>/<frame>/ (readable by --heads npy:DIR)");
  }
  AddThreadsOption(app, &a->threads);
}

void RegisterInfer(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<InferArgs>();
  auto data = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto force = std::make_shared<bool>(false);
  auto shard = std::make_shared<std::string>("0/1");
  auto shard_count = std::make_shared<int>(0);
  CLI::App* app = root.add_subcommand(
      "infer",
      "Run the CenterPose pipeline (heads, decoding, PnP, scale recovery) on a dataset and write per-frame "
      "detections with CenterPose's fields plus pose and 3D keypoints (docs/formats.md, Predictions)");
  app->add_option("--data", *data, "Dataset or suite folder (made by 'cpsim render' or 'cpsim run')")
      ->required();
  app->add_option("--out", *out, "Prediction folder to write (meta.json, predictions.jsonl)")->required();
  app->add_flag(
      "--force", *force,
      "Replace a non-empty --out (and --dump-heads) holding a previous cpsim output of the same kind");
  AddInferOptions(app, args.get(), true);
  app->add_option(
         "--shard", *shard,
         "Infer only shard I of N (the frames n % N == I, n counting the frames of every dataset in "
         "order), e.g. 3/8, or auto (from a Slurm array task or a Kubernetes Indexed Job); 'cpsim merge' "
         "joins the prediction shards (docs/cluster.md)")
      ->default_val("0/1");
  AddShardCountOption(app, shard_count.get());
  commands.push_back({app, [args, data, out, force, shard, shard_count] {
                        InferOptions o = args->ToOptions();
                        o.shard = ResolveShardOption(*shard, *shard_count, "infer");
                        const InferSummary s = RunInference(*data, *out, o, *force);
                        std::cout << "cpsim infer: " << s.frames << " frames, " << s.detections
                                  << " detections";
                        for (const auto& [status, n] : s.pose_status) std::cout << ", " << status << " " << n;
                        std::cout << "; predictions in " << *out << "\n";
                        return 0;
                      }});
}

void RegisterEval(CLI::App& root, CommandList& commands) {
  struct Args {
    std::string data, pred, out, protocol = "centerpose";
    int rotations = 100;
    bool no_mug_symmetry = false;
    bool force = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand("eval",
                                      "Evaluate predictions against the ground truth with the Objectron "
                                      "metrics: per-category and mean table in "
                                      "the layout of the paper's Table I, as Markdown, JSON and CSV, plus "
                                      "per-prediction records (JSON lines)");
  app->add_option("--data", args->data, "Dataset or suite folder")->required();
  app->add_option("--pred", args->pred,
                  "Prediction folder: made by 'cpsim infer', or in the external format (docs/formats.md, "
                  "\"External predictions\")")
      ->required();
  app->add_option("--out", args->out, "Report folder to write")->required();
  app->add_option(
         "--protocol", args->protocol,
         "centerpose (nearest-2D matching, confidence-ranked AP), objectron (Objectron's frame-order AP "
         "and thresholds), strict (one-to-one matching, duplicates are false positives)")
      ->default_val(args->protocol);
  app->add_option("--symmetric-rotations", args->rotations,
                  "Rotations N of the symmetric-object sweep (bottle, cup, mug)")
      ->default_val(args->rotations)
      ->check(CLI::Range(1, 100000));
  app->add_flag("--no-mug-symmetry", args->no_mug_symmetry, "Treat mugs as non-symmetric");
  app->add_flag("--force", args->force, "Replace a non-empty --out holding a previous cpsim report");
  commands.push_back({app, [args] {
                        EvalOptions o =
                            EvalOptions::ForProtocol(ParseProtocol(args->protocol, "--protocol", ""));
                        o.symmetry.rotations = args->rotations;
                        o.symmetry.mugs = !args->no_mug_symmetry;
                        o.Check();
                        namespace fs = std::filesystem;
                        const fs::path out = args->out;
                        CheckOutputApart({"--out", out}, {{"--data", args->data}, {"--pred", args->pred}});
                        const bool existed = fs::exists(out);
                        PrepareOutputDir(out, args->force, false, "report");
                        EvalReport report;
                        // Records stream to a temporary file (memory stays flat); on bad
                        // input nothing is left behind.
                        const fs::path records_path = out / "records.jsonl";
                        try {
                          WriteAtomicWith(records_path, [&](const fs::path& tmp) {
                            std::ofstream records(tmp, std::ios::binary);
                            if (!records) throw InputError(tmp.string(), "", "a writable file");
                            report = EvaluateStoredPredictions(args->data, args->pred, o, &records);
                            records.close();
                            if (!records) throw InputError(tmp.string(), "", "a writable file (disk full?)");
                          });
                        } catch (...) {
                          std::error_code ec;
                          if (!existed) fs::remove_all(out, ec);
                          throw;
                        }
                        WriteReportFiles(out, report);
                        std::cout << ReportToMarkdown(report);
                        std::cout << "cpsim eval: report in " << args->out
                                  << " (report.md, report.json, report.csv, "
                                  << "records.jsonl)\n";
                        return 0;
                      }});
}

}  // namespace cpsim::cli
