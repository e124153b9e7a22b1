// cpsim render / merge / scenes.
#include <cstdint>
#include <iostream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/prediction_shards.h"
#include "sim/cli/command.h"
#include "sim/cli/shard_option.h"
#include "sim/dataset/render_job.h"
#include "sim/scene/categories.h"
#include "sim/scene/scene_spec.h"

namespace cpsim::cli {

void AddThreadsOption(CLI::App* app, int* threads) {
  app->add_option("--threads", *threads,
                  "Worker threads (0 = all hardware threads). Outputs are byte-identical for any value.")
      ->default_val(0)
      ->check(CLI::Range(0, 1024));
}

CLI::Validator NonNegativeInteger() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (!text.empty() && text.find_first_not_of("0123456789") == std::string::npos) return "";
        return "a non-negative integer, got '" + text + "'";
      },
      "");
}

std::vector<std::string> SplitNonEmptyList(const std::string& text, const std::string& option) {
  std::vector<std::string> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  if (!text.empty() && out.empty()) {
    throw InputError(option, "", "a comma-separated list with at least one item, got '" + text + "'");
  }
  return out;
}

namespace {

struct RenderArgs {
  std::string scene;
  long long frames = 0;
  std::string seed;
  std::string out;
  int threads = 0;
  std::string shard = "0/1";
  int shard_count = 0;
  bool resume = false;
  bool force = false;
  std::string format = "cpsim";
  std::string png_compression = "fast";
  std::string depth_compression = "zip";
  std::string progress = "auto";
};

// --seed: a non-negative integer (CLI11 would accept "-1" for an unsigned).
std::uint64_t ParseSeedOption(const std::string& text) {
  try {
    size_t used = 0;
    const std::uint64_t seed = std::stoull(text, &used);
    if (used != text.size() || text[0] == '-') throw std::invalid_argument("");
    return seed;
  } catch (const std::exception&) {
    throw InputError("--seed", "", "a non-negative integer, got '" + text + "'");
  }
}

int RunRenderCommand(const RenderArgs& a) {
  sim::RenderJobOptions o;
  o.write.png_compression = sim::ParsePngCompression(a.png_compression);
  o.write.depth_compression = sim::ParseDepthCompression(a.depth_compression);
  const sim::SceneSpec spec = sim::LoadScene(a.scene);
  o.out = a.out;
  // --force clears the folder: never one holding the scene file being read.
  std::error_code ec;
  if (a.force && std::filesystem::exists(a.scene, ec)) {
    CheckOutputApart({"--out", o.out}, {{"--scene", a.scene}});
  }
  o.frames = a.frames;
  if (!a.seed.empty()) o.seed = ParseSeedOption(a.seed);
  o.threads = a.threads;
  o.shard = ResolveShardOption(a.shard, a.shard_count, "render");
  o.resume = a.resume;
  o.force = a.force;
  o.write.format = sim::ParseExportFormat(a.format);
  o.progress = sim::ParseProgressMode(a.progress);
  const sim::RenderJobResult r = sim::RenderDataset(spec, o);
  std::cout << "cpsim render: " << r.rendered << " frames rendered";
  if (r.skipped > 0) std::cout << ", " << r.skipped << " complete frames kept";
  std::cout << " in " << r.seconds << " s; dataset in " << a.out << "\n";
  return 0;
}

}  // namespace

void RegisterRender(CLI::App& root, CommandList& commands) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* app = root.add_subcommand(
      "render",
      "Render a dataset: frames 0..N-1 of a scene, each a pure function of (scene, seed, frame index), with "
      "RGB (PNG), depth and instance ids (OpenEXR) and an annotation JSON per frame (docs/formats.md).");
  app->add_option("--scene", args->scene,
                  "Scene: a YAML file (docs/scene-format.md) or a built-in name (bike, book, bottle, camera, "
                  "cereal_box, chair, cup, mug, laptop, shoe; see 'cpsim scenes')")
      ->required();
  app->add_option("--frames", args->frames, "Number of frames N (frames 0..N-1)")->required();
  app->add_option("--seed", args->seed, "Seed (default: the scene file's seed)");
  app->add_option("--out", args->out, "Output dataset folder (must be new or empty unless --force/--resume)")
      ->required();
  AddThreadsOption(app, &args->threads);
  app->add_option(
         "--shard", args->shard,
         "Render only shard I of N (frames with index % N == I), e.g. 3/8; shards merge with 'cpsim merge' "
         "or fill one shared folder. auto: I and N from a Slurm array task or a Kubernetes Indexed Job "
         "(docs/cluster.md)")
      ->default_val("0/1");
  AddShardCountOption(app, &args->shard_count);
  app->add_flag("--resume", args->resume,
                "Keep the complete frames of an interrupted run in --out and render the missing ones");
  app->add_flag("--force", args->force, "Replace a non-empty --out holding a previous cpsim dataset");
  app->add_option(
         "--format", args->format,
         "Also export: cpsim (only cpsim's layout), centerpose (CenterPose's JSON in its OpenGL frame), "
         "dope (DOPE/NVISII JSON)")
      ->default_val("cpsim");
  app->add_option(
         "--png-compression", args->png_compression,
         "PNG encoder: fast (the SUB filter on every row, zlib level 1, RLE strategy) or a zlib level "
         "0..9 with libpng's adaptive row filters (slower; level 1 is 1.5x slower than fast and no smaller "
         "on rendered frames)")
      ->default_val("fast");
  app->add_option(
         "--depth-compression", args->depth_compression,
         "Depth EXR compression: zip (smaller, 15-45 ms per frame) or none (1.8x larger files, ~3 ms)")
      ->default_val("zip");
  app->add_option("--progress", args->progress,
                  "Progress output: auto (a bar on a terminal, lines otherwise), bar, lines, none")
      ->default_val("auto");
  commands.push_back({app, [args] { return RunRenderCommand(*args); }});
}

void RegisterMerge(CLI::App& root, CommandList& commands) {
  struct Args {
    std::vector<std::string> shards;
    std::string out;
    bool force = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app = root.add_subcommand(
      "merge",
      "Merge shard folders of one dataset (same manifest) into one folder, checking every frame is present; "
      "or "
      "merge the prediction folders of 'cpsim infer --shard' into the folder one machine would have written");
  app->add_option("shards", args->shards, "Shard dataset folders, or prediction shard folders (any order)")
      ->required();
  app->add_option("--out", args->out, "Merged dataset (or prediction) folder")->required();
  app->add_flag("--force", args->force, "Replace a non-empty --out holding a previous cpsim dataset");
  commands.push_back({app, [args] {
                        std::vector<std::filesystem::path> shards(args->shards.begin(), args->shards.end());
                        if (IsPredictionFolder(shards.front())) {
                          MergePredictionShards(shards, args->out, args->force);
                        } else {
                          sim::MergeDatasets(shards, args->out, args->force);
                        }
                        std::cout << "cpsim merge: " << shards.size() << " shards merged into " << args->out
                                  << "\n";
                        return 0;
                      }});
}

void RegisterScenes(CLI::App& root, CommandList& commands) {
  struct Args {
    std::string show;
    bool resolved = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* app =
      root.add_subcommand("scenes", "List the built-in scenes, or print one (as a starting point)");
  app->add_option("--show", args->show, "Print this built-in scene file (or any scene file) to stdout");
  app->add_flag("--resolved", args->resolved,
                "With --show: print the resolved scene (every default filled in)");
  commands.push_back({app, [args] {
                        if (args->show.empty()) {
                          for (const auto& name : sim::CategoryNames()) std::cout << name << "\n";
                          return 0;
                        }
                        if (args->resolved) {
                          std::cout << sim::ResolvedSceneYaml(sim::LoadScene(args->show));
                        } else {
                          const std::string text = sim::BuiltinSceneText(args->show);
                          if (text.empty()) {
                            throw InputError(
                                "--show", "",
                                "a built-in scene name (see 'cpsim scenes'), got '" + args->show + "'");
                          }
                          std::cout << text;
                        }
                        return 0;
                      }});
}

}  // namespace cpsim::cli
