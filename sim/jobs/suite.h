// The built-in suite: the scenes of scenes/ rendered into one folder per
// category with a suite.json (docs/formats.md, "Suites"), as `cpsim run`,
// `cpsim ablate` and `cpsim regress` render it, and the pictures the HTML
// reports show rendered afterwards into frames rendered without images.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "pipeline/eval/records.h"
#include "sim/dataset/render_job.h"
#include "sim/scene/scene_spec.h"

namespace cpsim {

// The default suite: every built-in scene.
std::vector<std::string> DefaultSuite();

// Renders frames 0..frames-1 of the built-in scenes `categories` with `seed`
// into dir/<category>/ and writes dir/suite.json (what `cpsim run` renders);
// samples_per_pixel > 0 overrides the scenes' own. Progress lines go to `log`.
// images false: the frames are their annotations alone (no image files;
// sim::RenderJobOptions::images).
void RenderBuiltinSuite(const std::vector<std::string>& categories, long long frames, std::uint64_t seed,
                        int samples_per_pixel, int threads, sim::ProgressMode progress,
                        const std::filesystem::path& dir, std::ostream& log, bool images = true);
// The scenes RenderBuiltinSuite renders.
std::vector<sim::SceneSpec> BuiltinSuiteScenes(const std::vector<std::string>& categories,
                                               int samples_per_pixel);

// Renders the images of the frames the HTML report shows (PickBestWorst of
// `records`) into the datasets data/<folders[i]> of scenes[i] (a record names
// its dataset by scene name) that were rendered without them. What `cpsim run`
// and `cpsim ablate` do before writing index.html.
void RenderShownPictures(const std::filesystem::path& data, const std::vector<std::string>& folders,
                         const std::vector<sim::SceneSpec>& scenes, long long frames, std::uint64_t seed,
                         const RecordSet& records, int threads);

}  // namespace cpsim
