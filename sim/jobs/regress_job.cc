#include "sim/jobs/regress_job.h"

#include <unistd.h>

#include <ostream>
#include <string>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "sim/jobs/suite.h"
#include "sim/scene/scene_spec.h"

namespace fs = std::filesystem;

namespace cpsim {

namespace {

fs::path TemporaryWorkDir() {
  const fs::path base = fs::temp_directory_path();
  for (int k = 0; k < 1000; ++k) {
    const fs::path p = base / ("cpsim-regress-" + std::to_string(::getpid()) + "-" + std::to_string(k));
    std::error_code ec;
    if (fs::create_directory(p, ec)) return p;
  }
  throw InputError(base.string(), "", "a writable temporary folder");
}

}  // namespace

void RegressOptions::Check() const {
  if (golden.empty()) throw InputError("--golden", "", "a golden file");
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
}
GoldenFile MeasureGolden(const GoldenFile& golden, const RegressOptions& o, std::ostream& log) {
  o.Check();
  fs::path work = o.work;
  bool remove_work = false;
  fs::path data = o.data;
  if (data.empty() && !golden.data.empty()) {
    data = golden.data;
    if (data.is_relative()) data = o.golden.parent_path() / data;
  }
  struct Cleanup {
    fs::path dir;
    bool active = false;
    ~Cleanup() {
      std::error_code ec;
      if (active) fs::remove_all(dir, ec);
    }
  } cleanup;
  if (data.empty()) {
    if (work.empty()) {
      work = TemporaryWorkDir();
      remove_work = true;
    }
    cleanup.dir = work;
    cleanup.active = remove_work;
    if (!remove_work) CheckOutputApart({"--work", work}, {{"--golden", o.golden}});
    for (const auto& c : golden.categories) sim::BuiltinScene(c);
    PrepareOutputDir(work / "data", /*force=*/true, false, "dataset");
    // Regression compares metrics only: images only for heads that read them.
    bool pictures = false;
    for (const GoldenConfig& c : golden.configs) pictures = pictures || InferReadsImages(c.infer);
    RenderBuiltinSuite(golden.categories, golden.frames, golden.seed, golden.samples_per_pixel, o.threads,
                       sim::ProgressMode::kNone, work / "data", log, pictures);
    data = work / "data";
  }
  return MeasureGoldenConfigs(golden, OpenDatasets(data), o.threads, log);
}

RegressionResult RunRegression(const GoldenFile& golden, const RegressOptions& o, std::ostream& log) {
  for (size_t i = 0; i < golden.configs.size(); ++i) {
    if (golden.configs[i].metrics.is_null()) {
      throw InputError(o.golden.string(), "key 'configs[" + std::to_string(i) + "].metrics'",
                       "golden metrics (make them with 'cpsim regress --update')");
    }
  }
  return CompareGolden(golden, MeasureGolden(golden, o, log));
}

}  // namespace cpsim
