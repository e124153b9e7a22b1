// cpsim regress (docs/report.md, "Golden files").
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "sim/cli/command.h"
#include "sim/cli/infer_args.h"
#include "sim/jobs/regress_job.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

namespace {

struct RegressArgs {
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

// Adds the options; returns those that only make sense for a new golden file.
std::vector<CLI::Option*> AddRegressOptions(CLI::App* app, RegressArgs* args) {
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
  return creation;
}

// The golden file: read, or (--update of a missing file) made from the options.
GoldenFile GoldenFileOf(const RegressArgs& a, const RegressOptions& ro,
                        const std::vector<CLI::Option*>& creation) {
  const bool exists = fs::exists(ro.golden);
  GoldenFile golden;
  if (exists) {
    for (const CLI::Option* opt : creation) {
      if (opt->count() > 0) {
        throw InputError(opt->get_name(), "",
                         "no configuration option with an existing golden file (" + ro.golden.string() +
                             " defines its suite and configurations)");
      }
    }
    golden = ReadGoldenFile(ro.golden);
  } else {
    if (!a.update) {
      throw InputError(ro.golden.string(), "", "an existing golden file (create one with --update)");
    }
    golden.description = a.description;
    golden.categories = SplitNonEmptyList(a.categories, "--categories");
    golden.frames = a.frames;
    golden.seed = a.seed;
    golden.samples_per_pixel = a.spp;
    if (!a.data.empty()) golden.data = fs::absolute(a.data).string();
    golden.protocol = ParseProtocol(a.protocol, "--protocol", "");
    golden.tolerances = DefaultGoldenTolerances();
    GoldenConfig c;
    c.name = a.name;
    c.infer = a.infer.ToOptions();
    golden.configs.push_back(c);
  }
  return golden;
}

int RunRegressCommand(const RegressArgs& a, const std::vector<CLI::Option*>& creation) {
  RegressOptions ro;
  ro.golden = a.golden;
  ro.data = a.data;
  ro.work = a.work;
  ro.threads = a.infer.threads;
  const GoldenFile golden = GoldenFileOf(a, ro, creation);
  if (a.update) {
    const GoldenFile measured = MeasureGolden(golden, ro, std::cerr);
    WriteFileAtomic(ro.golden, DumpJson(GoldenToJson(measured)));
    std::cout << "cpsim regress: wrote " << measured.configs.size() << " configuration"
              << (measured.configs.size() == 1 ? "" : "s") << " into " << ro.golden.string() << "\n";
    return 0;
  }
  const RegressionResult r = RunRegression(golden, ro, std::cerr);
  if (r.ok()) {
    std::cout << "cpsim regress: OK, " << r.compared << " values within tolerance of " << ro.golden.string()
              << "\n";
    return 0;
  }
  std::cout << "cpsim regress: REGRESSION, " << r.mismatches.size() << " of " << r.compared
            << " values outside tolerance of " << ro.golden.string() << "\n\n"
            << r.DiffTable();
  return 1;
}

}  // namespace

void RegisterRegress(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<RegressArgs>();
  args->infer.heads = "synthetic:typical";
  CLI::App* app = root.add_subcommand(
      "regress",
      "Regression check: run the suite and configurations of a golden file and compare every metric with its "
      "golden value within the file's per-metric tolerance; prints a diff table and exits 1 on a regression. "
      "--update (re)writes the golden values; on a missing file it creates one from the options below "
      "(docs/report.md)");
  const std::vector<CLI::Option*> creation = AddRegressOptions(app, args.get());
  commands.push_back({app, [args, creation] { return RunRegressCommand(*args, creation); }});
}

}  // namespace cpsim::cli
