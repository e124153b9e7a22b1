// cpsim ablate / regress (docs/ablation.md, docs/report.md).
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "sim/cli/ablate_job.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

void RegisterAblate(CLI::App& root, CommandList& commands) {
  struct Args {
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
  auto args = std::make_shared<Args>();
  args->infer.heads = "synthetic:typical";
  CLI::App* app = root.add_subcommand(
      "ablate",
      "Ablations of the paper on a rendered (or given) suite: Table II (the 5 decoding strategies), Table "
      "III "
      "(keypoint lifting, predicted dims, ground-truth dims; book / laptop / others / mean) and sweeps of "
      "every "
      "synthetic-network error term; writes Markdown, CSV and JSON tables, PNG plots and an HTML report "
      "(docs/ablation.md)");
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
  commands.push_back(
      {app, [args] {
         AblateOptions o;
         o.out = args->out;
         o.data = args->data;
         o.categories = SplitNonEmptyList(args->categories, "--categories");
         o.frames = args->frames;
         o.seed = args->seed;
         o.samples_per_pixel = args->spp;
         o.infer = args->infer.ToOptions();
         o.threads = args->infer.threads;
         o.eval = EvalOptions::ForProtocol(ParseProtocol(args->protocol, "--protocol", ""));
         o.progress = sim::ParseProgressMode(args->progress);
         o.force = args->force;
         o.html = !args->no_html;
         o.all_images = args->all_images;
         o.table2 = o.table3 = o.sweeps = false;
         for (const auto& g : SplitNonEmptyList(args->grids, "--grids")) {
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
         o.strategies.clear();
         for (const auto& s : SplitNonEmptyList(args->strategies, "--strategies"))
           o.strategies.push_back(ParseStrategy(s));
         o.sweep_specs.clear();
         if (args->sweep_terms == "all") {
           o.sweep_specs = DefaultSweeps();
         } else if (args->sweep_terms != "none") {
           for (const auto& t : SplitNonEmptyList(args->sweep_terms, "--sweep-terms")) {
             const SweepSpec* d = FindDefaultSweep(t);
             if (d == nullptr) {
               throw InputError("--sweep-terms", "", "all, none or default sweep terms, got '" + t + "'");
             }
             o.sweep_specs.push_back(*d);
           }
         }
         // Heads from a preset file (a calibrated network): the default sweeps are
         // centred on the file's values.
         if (o.infer.heads.kind == HeadSourceSpec::Kind::kSynthetic && !o.infer.heads.preset_file.empty()) {
           const SyntheticNetworkOptions centre = SyntheticOptionsFor(o.infer.heads, o.infer.head_options);
           for (auto& spec : o.sweep_specs) {
             spec = CentredSweep(spec, GetSyntheticParameter(centre, spec.term));
           }
         }
         for (const auto& text : args->sweeps) {
           const SweepSpec s = ParseSweepSpec(text);
           bool replaced = false;
           for (auto& existing : o.sweep_specs) {
             if (existing.term == s.term) {
               existing = s;
               replaced = true;
             }
           }
           if (!replaced) o.sweep_specs.push_back(s);
         }
         // --progress none silences the progress log too (an error stays one line).
         std::ostringstream quiet;
         std::ostream& log =
             o.progress == sim::ProgressMode::kNone ? static_cast<std::ostream&>(quiet) : std::cerr;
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
       }});
}

void RegisterRegress(CLI::App& root, CommandList& commands) {
  struct Args {
    std::string golden;
    bool update = false;
    std::string data;
    std::string work;
    // Only for --update of a golden file that does not exist yet:
    std::string name = "default";
    std::string description;
    std::string categories = "bike,book,bottle,chair,laptop,mug";
    long long frames = 3;
    unsigned long long seed = 1;
    int spp = 1;
    std::string protocol = "centerpose";
    InferArgs infer;
  };
  auto args = std::make_shared<Args>();
  args->infer.heads = "synthetic:typical";
  CLI::App* app = root.add_subcommand(
      "regress",
      "Regression check: run the suite and configurations of a golden file and compare every metric with its "
      "golden value within the file's per-metric tolerance; prints a diff table and exits 1 on a regression. "
      "--update (re)writes the golden values; on a missing file it creates one from the options below "
      "(docs/report.md)");
  app->add_option("--golden", args->golden, "Golden file (JSON, cpsim-regression-golden)")->required();
  app->add_flag(
      "--update", args->update,
      "Write the measured values into the golden file instead of comparing (creates it if missing)");
  app->add_option(
      "--data", args->data,
      "Use this dataset or suite instead of the golden file's suite (e.g. the frames your npy heads "
      "belong to)");
  app->add_option("--work", args->work,
                  "Folder for the rendered suite (default: a temporary folder, removed)");
  std::vector<CLI::Option*> creation;
  creation.push_back(app->add_option("--name", args->name, "New golden file: name of its configuration")
                         ->default_val(args->name));
  creation.push_back(
      app->add_option("--description", args->description, "New golden file: one line saying what it guards"));
  creation.push_back(app->add_option("--categories", args->categories,
                                     "New golden file: built-in scenes of its suite (ignored with --data)")
                         ->default_val(args->categories));
  creation.push_back(app->add_option("--frames", args->frames, "New golden file: frames per category")
                         ->default_val(args->frames)
                         ->check(CLI::Range(1LL, 100000LL)));
  creation.push_back(app->add_option("--data-seed", args->seed, "New golden file: seed of its suite")
                         ->default_val(args->seed)
                         ->check(NonNegativeInteger()));
  creation.push_back(app->add_option("--spp", args->spp, "New golden file: samples per pixel of its suite")
                         ->default_val(args->spp)
                         ->check(CLI::Range(1, 4096)));
  creation.push_back(
      app->add_option("--protocol", args->protocol, "New golden file: centerpose, objectron, strict")
          ->default_val(args->protocol));
  creation.push_back(
      app->add_option("--heads", args->infer.heads,
                      "New golden file: head source (oracle, synthetic[:PRESET], npy:DIR, onnx:MODEL)")
          ->default_val(args->infer.heads));
  creation.push_back(
      app->add_option("--synthetic", args->infer.synthetic, "New golden file: synthetic overrides"));
  creation.push_back(app->add_option("--seed", args->infer.seed, "New golden file: head seed")
                         ->default_val(args->infer.seed)
                         ->check(NonNegativeInteger()));
  creation.push_back(app->add_option("--strategy", args->infer.strategy, "New golden file: decoding strategy")
                         ->default_val(args->infer.strategy));
  creation.push_back(app->add_option("--dims", args->infer.dims, "New golden file: predicted, gt or lifting")
                         ->default_val(args->infer.dims));
  creation.push_back(
      app->add_option("--scale", args->infer.scale, "New golden file: plane, depth, gt or none")
          ->default_val(args->infer.scale));
  creation.push_back(app->add_option("--input-size", args->infer.input_size,
                                     "New golden file: network input N or WxH (default 512, or the size an "
                                     "onnx:MODEL declares)"));
  creation.push_back(app->add_option("--resize", args->infer.resize, "New golden file: letterbox or stretch")
                         ->default_val(args->infer.resize));
  AddThreadsOption(app, &args->infer.threads);
  commands.push_back(
      {app, [args, creation] {
         RegressOptions ro;
         ro.golden = args->golden;
         ro.data = args->data;
         ro.work = args->work;
         ro.threads = args->infer.threads;
         const bool exists = fs::exists(ro.golden);
         GoldenFile golden;
         if (exists) {
           for (const CLI::Option* opt : creation) {
             if (opt->count() > 0) {
               throw InputError(opt->get_name(), "",
                                "no configuration option with an existing golden file (" +
                                    ro.golden.string() + " defines its suite and configurations)");
             }
           }
           golden = ReadGoldenFile(ro.golden);
         } else {
           if (!args->update) {
             throw InputError(ro.golden.string(), "", "an existing golden file (create one with --update)");
           }
           golden.description = args->description;
           golden.categories = SplitNonEmptyList(args->categories, "--categories");
           golden.frames = args->frames;
           golden.seed = args->seed;
           golden.samples_per_pixel = args->spp;
           if (!args->data.empty()) golden.data = fs::absolute(args->data).string();
           golden.protocol = ParseProtocol(args->protocol, "--protocol", "");
           golden.tolerances = DefaultGoldenTolerances();
           GoldenConfig c;
           c.name = args->name;
           c.infer = args->infer.ToOptions();
           golden.configs.push_back(c);
         }
         if (args->update) {
           const GoldenFile measured = MeasureGolden(golden, ro, std::cerr);
           WriteFileAtomic(ro.golden, DumpJson(GoldenToJson(measured)));
           std::cout << "cpsim regress: wrote " << measured.configs.size() << " configuration"
                     << (measured.configs.size() == 1 ? "" : "s") << " into " << ro.golden.string() << "\n";
           return 0;
         }
         const RegressionResult r = RunRegression(golden, ro, std::cerr);
         if (r.ok()) {
           std::cout << "cpsim regress: OK, " << r.compared << " values within tolerance of "
                     << ro.golden.string() << "\n";
           return 0;
         }
         std::cout << "cpsim regress: REGRESSION, " << r.mismatches.size() << " of " << r.compared
                   << " values outside tolerance of " << ro.golden.string() << "\n\n"
                   << r.DiffTable();
         return 1;
       }});
}

}  // namespace cpsim::cli
