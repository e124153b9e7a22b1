#include "sim/jobs/suite.h"

#include <map>
#include <ostream>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "pipeline/report/report_html.h"
#include "sim/scene/categories.h"

namespace fs = std::filesystem;

namespace cpsim {

std::vector<std::string> DefaultSuite() { return sim::CategoryNames(); }

std::vector<sim::SceneSpec> BuiltinSuiteScenes(const std::vector<std::string>& categories, int spp) {
  std::vector<sim::SceneSpec> scenes;
  for (const auto& c : categories) {
    scenes.push_back(sim::BuiltinScene(c));
    if (spp > 0) scenes.back().render.samples_per_pixel = spp;
  }
  return scenes;
}

void RenderBuiltinSuite(const std::vector<std::string>& categories, long long frames, std::uint64_t seed,
                        int spp, int threads, sim::ProgressMode progress, const fs::path& dir,
                        std::ostream& log, bool images) {
  const std::vector<sim::SceneSpec> scenes = BuiltinSuiteScenes(categories, spp);
  for (size_t i = 0; i < scenes.size(); ++i) {
    sim::RenderJobOptions r;
    r.images = images;
    r.out = dir / categories[i];
    r.frames = frames;
    r.seed = seed;
    r.threads = threads;
    r.progress = progress;
    r.log = &log;
    r.label = "render " + categories[i];
    sim::RenderDataset(scenes[i], r);
  }
  WriteSuiteIndex(dir, categories);
}

void RenderShownPictures(const fs::path& data, const std::vector<std::string>& folders,
                         const std::vector<sim::SceneSpec>& scenes, long long frames, std::uint64_t seed,
                         const RecordSet& records, int threads) {
  CPSIM_CHECK(folders.size() == scenes.size(), "RenderShownPictures: a folder per scene");
  std::map<std::string, std::vector<long long>> shown;
  for (const OverlayPick& p : PickBestWorst(records)) shown[p.dataset].push_back(p.frame_index);
  std::vector<size_t> with_shown;  // indices of the scenes that have shown frames
  for (size_t i = 0; i < scenes.size(); ++i) {
    if (shown.count(scenes[i].name) > 0) with_shown.push_back(i);
  }
  // A few frames per dataset (two in `cpsim run`): datasets side by side, each
  // on its share of the threads, keep every core busy (one dataset at a time
  // waits for its slower frame); the bytes do not depend on it.
  const int total = ResolveThreads(threads);
  const int side_by_side = std::max(1, std::min<int>(total, static_cast<int>(with_shown.size())));
  ParallelFor(static_cast<long long>(with_shown.size()), side_by_side, [&](long long t) {
    const size_t i = with_shown[static_cast<size_t>(t)];
    sim::RenderJobOptions r;
    r.out = data / folders[i];
    r.frames = frames;
    r.seed = seed;
    r.threads = std::max(1, total / side_by_side);
    r.resume = true;
    r.only_frames = shown.at(scenes[i].name);
    r.progress = sim::ProgressMode::kNone;
    sim::RenderDataset(scenes[i], r);
  });
}

}  // namespace cpsim
