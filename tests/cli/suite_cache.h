// A rendered suite shared by the test processes of one build (ctest runs every
// TEST in its own process): rendered once into
//   <tmp>/cpsim_tests/suites/<name>-b<hash of the build folder>-<mtime of the built cpsim binary>/
// and reused while that binary is unchanged: rendering is a pure function of
// scene, seed and frame index, and cpsim links the renderer, so a rebuilt
// renderer gets a fresh folder. (Tests using this depend on the cpsim target.)
// Concurrent first users each render into a private folder and rename it into
// place; the loser discards its copy.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/report/ablation_report.h"
#include "sim/jobs/ablate_job.h"
#include "sim/jobs/regress_job.h"
#include "sim/jobs/run_job.h"

namespace cpsim::testing {

inline std::filesystem::path CachedSuite(const std::string& name, const std::vector<std::string>& categories,
                                         long long frames, std::uint64_t seed, int samples_per_pixel = 1) {
  namespace fs = std::filesystem;
  std::error_code ec;
  auto exe_time = fs::last_write_time(fs::path(CPSIM_BINARY_DIR) / "cpsim", ec);
  if (ec) exe_time = fs::last_write_time(fs::read_symlink("/proc/self/exe", ec), ec);
  const fs::path root = fs::temp_directory_path() / "cpsim_tests" / "suites";
  // Keyed by the build folder too: several build folders on one machine (one
  // per engineer or CI job) must not remove each other's suites while in use.
  const std::string prefix =
      name + "-b" + std::to_string(std::hash<std::string>()(std::string(CPSIM_BINARY_DIR)) % 1000000007ULL) +
      "-";
  const fs::path dir =
      root / (prefix + std::to_string(static_cast<long long>(exe_time.time_since_epoch().count())));
  if (fs::exists(dir / "suite.json")) return dir;
  fs::create_directories(root);
  // Suites of earlier builds of this build folder are stale: remove them.
  for (const auto& e : fs::directory_iterator(root, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0 && e.path() != dir) fs::remove_all(e.path(), ec);
  }
  const fs::path tmp = root / (name + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  std::ostringstream log;
  RenderBuiltinSuite(categories, frames, seed, samples_per_pixel, 0, sim::ProgressMode::kNone, tmp, log);
  fs::rename(tmp, dir, ec);
  if (ec) fs::remove_all(tmp, ec);  // another process was first
  return dir;
}

// The suite most cli tests use: all 10 categories, 8 frames each, data seed 3,
// 1 sample per pixel (synthetic and oracle heads read no pixels). The
// environment variable CPSIM_TEST_SUITE_SEED picks another data seed, to check
// that the statistical margins of the tests hold beyond the default seed
// (docs/ablation.md); CI leaves it unset.
inline std::filesystem::path AllCategoriesSuite() {
  std::uint64_t seed = 3;
  if (const char* env = std::getenv("CPSIM_TEST_SUITE_SEED")) seed = std::strtoull(env, nullptr, 10);
  return CachedSuite("all10x8-seed" + std::to_string(seed), DefaultSuite(), 8, seed, 1);
}

}  // namespace cpsim::testing
