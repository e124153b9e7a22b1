// cpsim run: the main job.
#include <iomanip>
#include <iostream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/eval/report_io.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"
#include "sim/jobs/run_job.h"

namespace cpsim::cli {

void RegisterRun(CLI::App& root, CommandList& commands) {
  struct Args {
    std::string out = "cpsim-out";
    std::string categories;
    long long frames = 20;
    unsigned long long seed = 1;
    std::string protocol = "centerpose";
    std::string progress = "auto";
    bool force = false;
    bool no_html = false;
    bool all_images = false;
    InferArgs infer;
  };
  auto args = std::make_shared<Args>();
  args->infer.heads = "synthetic:typical";
  CLI::App* app = root.add_subcommand("run",
                                      "The main job: render the default suite (every category, fixed seed), "
                                      "run the synthetic network at preset "
                                      "typical with Disp.+Heatmap decoding and ground-plane scale, evaluate, "
                                      "print the per-category table in the "
                                      "layout of the paper's Table I and write the report");
  app->add_option("--out", args->out, "Run folder (data/, pred/, report/); a previous run there is replaced")
      ->default_val(args->out);
  app->add_option(
      "--categories", args->categories,
      "Comma-separated categories (default: all of bike, book, bottle, camera, cereal_box, chair, cup, "
      "mug, laptop, shoe)");
  app->add_option("--frames", args->frames, "Frames per category")->default_val(args->frames);
  app->add_option("--data-seed", args->seed, "Seed of the rendered suite")
      ->default_val(args->seed)
      ->check(NonNegativeInteger());
  app->add_option("--protocol", args->protocol, "Evaluation protocol: centerpose, objectron, strict")
      ->default_val(args->protocol);
  app->add_option("--progress", args->progress, "Progress output: auto, bar, lines, none")
      ->default_val(args->progress);
  app->add_flag("--force", args->force,
                "Accepted for scripts: a previous run folder is replaced without it, any other non-empty "
                "folder is refused even with it (docs/cli.md)");
  app->add_flag("--no-html", args->no_html, "Do not write the HTML report (report/index.html)");
  app->add_flag(
      "--all-images", args->all_images,
      "Render the images (RGB, depth, ids) of every frame (default: unless the heads are onnx: or the "
      "scale is depth, only the frames the HTML report shows get them; docs/formats.md)");
  AddInferOptions(app, &args->infer, false);
  commands.push_back({app, [args] {
                        RunOptions o;
                        o.out = args->out;
                        o.categories = SplitNonEmptyList(args->categories, "--categories");
                        o.frames = args->frames;
                        o.seed = args->seed;
                        o.infer = args->infer.ToOptions();
                        o.threads = args->infer.threads;
                        o.eval = EvalOptions::ForProtocol(ParseProtocol(args->protocol, "--protocol", ""));
                        o.progress = sim::ParseProgressMode(args->progress);
                        o.force = args->force;
                        o.html = !args->no_html;
                        o.all_images = args->all_images;
                        const RunResult r = RunMainJob(o, std::cerr);
                        std::cout << ReportToMarkdown(r.report);
                        std::cout << std::fixed << std::setprecision(1) << "\ncpsim run: rendered in "
                                  << r.render_seconds << " s, inference " << r.infer_seconds
                                  << " s, evaluation " << r.eval_seconds << " s, HTML report "
                                  << r.html_seconds << " s\n"
                                  << "cpsim run: wrote " << o.out.string() << "/data (datasets), "
                                  << o.out.string() << "/pred (predictions), " << o.out.string()
                                  << "/report (report.md, report.json, report.csv, records.jsonl"
                                  << (o.html ? ", index.html" : "") << ")\n";
                        return 0;
                      }});
}

}  // namespace cpsim::cli
