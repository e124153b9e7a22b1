// `cpsim ablate` (docs/ablation.md): render the built-in suite (or open
// --data), run the ablation (pipeline/experiment/ablation.h) and write its folder
// (pipeline/report/ablation_report.h).
//
// Determinism: every file is a function of the options: byte-identical for any
// thread count; files contain no timings and no absolute output paths.
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "pipeline/experiment/ablation.h"
#include "sim/dataset/render_job.h"

namespace cpsim {

// The ablation's options (AblationOptions: grids, base configuration, protocol,
// threads; `data` and `frames` as below) and the job's.
struct AblateOptions : AblationOptions {
  // Inherited: data = dataset or suite to reuse (empty = render one); frames =
  // per category (0 = 20 when rendering, all with --data).
  std::filesystem::path out = "cpsim-ablate";  // folder: data/ (if rendered), tables, plots/, report/
  std::vector<std::string> categories;         // render: scenes (empty = all 10); --data: keep only these
  std::uint64_t seed = 1;                      // seed of the rendered suite (as `cpsim run --data-seed`)
  int samples_per_pixel = 0;                   // render: override the scenes' samples per pixel (0 = keep);
                              // synthetic and oracle heads read no pixels, so metrics do not change
  bool force = false;  // replace a non-empty --out that is not an ablation folder
  sim::ProgressMode progress = sim::ProgressMode::kAuto;  // rendering progress
  bool html = true;                                       // write report/index.html
  bool all_images = false;  // render: every frame's images (default: only those index.html shows, unless the
                            // heads read pixels)

  // Throws InputError naming the option ("--spp", "--frames", "--strategies", ...).
  void Check() const;
};

struct AblateJobResult {
  AblationResult ablation;
  double render_seconds = 0.0;  // 0 with --data
  double ablate_seconds = 0.0;
};

// The whole `cpsim ablate`: render (or open --data), RunAblation, and write into
// options.out: ablate.json (marker), ablation.md / ablation.json / table2.csv /
// table3.csv / sweeps.csv, plots/sweep_<term>.png, report/ (the base
// configuration's report.{md,json,csv} and index.html).
AblateJobResult RunAblateJob(const AblateOptions& options, std::ostream& log);

}  // namespace cpsim
