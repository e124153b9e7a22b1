// cpsim ablate (docs/ablation.md).
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/report/ablation_report.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"
#include "sim/jobs/ablate_job.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

namespace {

struct AblateArgs {
  std::string out = "cpsim-ablate";
  std::string data;
  std::string categories;
  long long frames = 0;
  unsigned long long seed = 1;
  int spp = 0;
  std::string grids = "table2,table3,sweeps";
  std::string strategies = "displacement,heatmap,distance,sampling,disp_heatmap";
  std::string sweep_terms = "all";
  std::vector<std::string> sweeps;
  std::string protocol = "centerpose";
  std::string progress = "auto";
  bool force = false;
  bool no_html = false;
  bool all_images = false;
  InferArgs infer;
};

void AddAblateOptions(CLI::App* app, AblateArgs* args) {
  app->add_option("--out", args->out,
                  "Output folder (data/, tables, plots/, report/); a previous ablation is replaced")
      ->default_val(args->out);
  app->add_option("--data", args->data,
                  "Reuse this dataset or suite (e.g. a 'cpsim run' folder's data/) instead of rendering one");
  app->add_option(
      "--categories", args->categories,
      "Comma-separated categories: the scenes to render (default all 10), or with --data the datasets "
      "to keep");
  app->add_option(
         "--frames", args->frames,
         "Frames per category: rendered (default 20), or with --data the first N of each dataset (default "
         "all)")
      ->check(CLI::Range(0LL, 100000LL));
  app->add_option("--data-seed", args->seed, "Seed of the rendered suite (as 'cpsim run --data-seed')")
      ->default_val(args->seed)
      ->check(NonNegativeInteger());
  app->add_option(
         "--spp", args->spp,
         "Render with this many samples per pixel (0 = the scenes' own, 4); synthetic and oracle heads read "
         "no pixels, so only the overlay pictures change")
      ->default_val(args->spp)
      ->check(CLI::Range(0, 4096));
  app->add_option("--grids", args->grids, "Comma-separated grids to run: table2, table3, sweeps")
      ->default_val(args->grids);
  app->add_option("--strategies", args->strategies,
                  "Strategies of Table II and of the sweeps' strategy series")
      ->default_val(args->strategies);
  app->add_option(
         "--sweep-terms", args->sweep_terms,
         "Which default sweeps to run: all, none, or a comma-separated list of terms (miss_base, "
         "score_sigma, center_sigma, wh_sigma, disp_sigma, vertex_sigma, missing_base, dims_sigma, "
         "yaw_flip, fp_rate, heatmap_noise); with --heads synthetic:FILE their levels are 0, c/2, c, "
         "3c/2, 2c around the file's value c")
      ->default_val(args->sweep_terms);
  app->add_option(
      "--sweep", args->sweeps,
      "TERM=V1,V2,...: sweep levels of a synthetic-network parameter (replaces a default sweep's levels, "
      "or adds a sweep); repeatable");
  app->add_option("--protocol", args->protocol,
                  "Evaluation protocol of every table: centerpose, objectron, strict")
      ->default_val(args->protocol);
  app->add_option(
         "--progress", args->progress,
         "Rendering and ablation progress on stderr: auto, bar, lines, none (none: nothing but errors)")
      ->default_val(args->progress);
  app->add_flag("--force", args->force,
                "Accepted for scripts: a previous ablation folder is replaced without it, any other "
                "non-empty folder is refused even with it (docs/cli.md)");
  app->add_flag("--no-html", args->no_html, "Do not write report/index.html");
  app->add_flag(
      "--all-images", args->all_images,
      "Render the images (RGB, depth, ids) of every frame (default: unless the heads are onnx: or the "
      "scale is depth, only the frames index.html shows get them; docs/formats.md)");
  AddInferOptions(app, &args->infer, false);
}

// --grids.
void SetGrids(const AblateArgs& a, AblateOptions* out) {
  AblateOptions& o = *out;
  o.table2 = o.table3 = o.sweeps = false;
  for (const auto& g : SplitNonEmptyList(a.grids, "--grids")) {
    if (g == "table2") {
      o.table2 = true;
    } else if (g == "table3") {
      o.table3 = true;
    } else if (g == "sweeps") {
      o.sweeps = true;
    } else {
      throw InputError("--grids", "", "table2, table3 or sweeps, got '" + g + "'");
    }
  }
}

// --sweep-terms, centred on a preset file's values, then --sweep.
std::vector<SweepSpec> SweepSpecsOf(const AblateArgs& a, const AblateOptions& o) {
  std::vector<SweepSpec> specs;
  if (a.sweep_terms == "all") {
    specs = DefaultSweeps();
  } else if (a.sweep_terms != "none") {
    for (const auto& t : SplitNonEmptyList(a.sweep_terms, "--sweep-terms")) {
      const SweepSpec* d = FindDefaultSweep(t);
      if (d == nullptr) {
        throw InputError("--sweep-terms", "", "all, none or default sweep terms, got '" + t + "'");
      }
      specs.push_back(*d);
    }
  }
  // Heads from a preset file (a calibrated network): the default sweeps are
  // centred on the file's values.
  if (o.infer.heads.kind == HeadSourceSpec::Kind::kSynthetic && !o.infer.heads.preset_file.empty()) {
    const SyntheticNetworkOptions centre = SyntheticOptionsFor(o.infer.heads, o.infer.head_options);
    for (auto& spec : specs) {
      spec = CentredSweep(spec, GetSyntheticParameter(centre, spec.term));
    }
  }
  for (const auto& text : a.sweeps) {
    const SweepSpec s = ParseSweepSpec(text);
    bool replaced = false;
    for (auto& existing : specs) {
      if (existing.term == s.term) {
        existing = s;
        replaced = true;
      }
    }
    if (!replaced) specs.push_back(s);
  }
  return specs;
}

AblateOptions ToAblateOptions(const AblateArgs& a) {
  AblateOptions o;
  o.out = a.out;
  o.data = a.data;
  o.categories = SplitNonEmptyList(a.categories, "--categories");
  o.frames = a.frames;
  o.seed = a.seed;
  o.samples_per_pixel = a.spp;
  o.infer = a.infer.ToOptions();
  o.threads = a.infer.threads;
  o.eval = EvalOptions::ForProtocol(ParseProtocol(a.protocol, "--protocol", ""));
  o.progress = sim::ParseProgressMode(a.progress);
  o.force = a.force;
  o.html = !a.no_html;
  o.all_images = a.all_images;
  SetGrids(a, &o);
  o.strategies.clear();
  for (const auto& s : SplitNonEmptyList(a.strategies, "--strategies"))
    o.strategies.push_back(ParseStrategy(s));
  o.sweep_specs = SweepSpecsOf(a, o);
  return o;
}

int RunAblateCommand(const AblateArgs& a) {
  const AblateOptions o = ToAblateOptions(a);
  // --progress none silences the progress log too (an error stays one line).
  std::ostringstream quiet;
  std::ostream& log = o.progress == sim::ProgressMode::kNone ? static_cast<std::ostream&>(quiet) : std::cerr;
  const AblateJobResult r = RunAblateJob(o, log);
  std::cout << AblationToMarkdown(r.ablation);
  std::cout << std::fixed << std::setprecision(1) << "cpsim ablate: rendered in " << r.render_seconds
            << " s, ablation " << r.ablate_seconds << " s (" << r.ablation.configurations
            << " configurations from " << r.ablation.heads_variants << " heads variants)\n"
            << "cpsim ablate: wrote " << o.out.string()
            << "/ (ablation.md, ablation.json, table2.csv, table3.csv, sweeps.csv, plots/, "
               "report/"
            << (o.html ? "index.html" : "") << ")\n";
  return 0;
}

}  // namespace

void RegisterAblate(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<AblateArgs>();
  args->infer.heads = "synthetic:typical";
  CLI::App* app = root.add_subcommand(
      "ablate",
      "Ablations of the paper on a rendered (or given) suite: Table II (the 5 decoding strategies), "
      "Table III (keypoint lifting, predicted dims, ground-truth dims; book / laptop / others / mean) and "
      "sweeps of every synthetic-network error term; writes Markdown, CSV and JSON tables, PNG plots and "
      "an HTML report (docs/ablation.md)");
  AddAblateOptions(app, args.get());
  commands.push_back({app, [args] { return RunAblateCommand(*args); }});
}

}  // namespace cpsim::cli
