#include "sim/jobs/ablate_job.h"

#include <chrono>
#include <map>
#include <ostream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/report/ablation_report.h"
#include "pipeline/report/report_html.h"
#include "sim/jobs/suite.h"
#include "sim/scene/scene_spec.h"

namespace fs = std::filesystem;

namespace cpsim {

void AblateOptions::Check() const {
  if (samples_per_pixel < 0 || samples_per_pixel > 4096) {
    throw InputError("--spp", "", "samples per pixel in [1, 4096] (0 = the scenes' own)");
  }
  AblationOptions::Check();
}

namespace {

// A previous ablation folder (its marker says so) is replaced, with or without
// --force; a folder holding anything else is refused (PrepareOutputDir).
void PrepareAblateDir(const fs::path& out, bool force) {
  PrepareOutputDir(out, force || OutputMarkerKind(out) == "ablation", false, "ablation");
}

std::vector<DatasetIndex> SelectDatasets(const fs::path& data, const std::vector<std::string>& categories) {
  std::vector<DatasetIndex> all = OpenDatasets(data);
  if (categories.empty()) return all;
  std::vector<DatasetIndex> out;
  for (const auto& c : categories) {
    bool found = false;
    for (const auto& d : all) {
      if (d.manifest.category == c || d.manifest.scene == c) {
        out.push_back(d);
        found = true;
      }
    }
    if (!found) throw InputError(data.string(), "", "a dataset of category '" + c + "' (from --categories)");
  }
  return out;
}

}  // namespace

AblateJobResult RunAblateJob(const AblateOptions& o, std::ostream& log) {
  o.Check();
  std::vector<std::string> categories = o.categories;
  std::vector<DatasetIndex> datasets;
  if (o.data.empty()) {
    if (categories.empty()) categories = DefaultSuite();
    for (const auto& c : categories) sim::BuiltinScene(c);  // validates names before anything is written
  } else {
    datasets = SelectDatasets(o.data, categories);  // bad data fails before anything is written
  }
  // A previous ablation folder is replaced: never one holding what this run reads.
  CheckOutputApart({"--out", o.out}, {{"--data", o.data}, {"--heads", o.infer.heads.path}});
  std::error_code ec;
  const bool existed = fs::exists(o.out, ec);
  PrepareAblateDir(o.out, o.force);
  AblateJobResult job;
  // Rendered here: images only for heads that read them, or (after the
  // ablation) for the frames index.html shows.
  const bool pictures = !o.data.empty() || o.all_images || InferReadsImages(o.infer);
  try {
    OrderedJson marker;
    marker["format"] = "cpsim-ablate";
    marker["version"] = 1;
    WriteFileAtomic(o.out / "ablate.json", DumpJson(marker));
    if (o.data.empty()) {
      const auto t0 = std::chrono::steady_clock::now();
      const fs::path data = o.out / "data";
      RenderBuiltinSuite(categories, o.frames > 0 ? o.frames : 20, o.seed, o.samples_per_pixel, o.threads,
                         o.progress, data, log, pictures);
      job.render_seconds = SecondsSince(t0);
      datasets = OpenDatasets(data);
    }
    const auto t0 = std::chrono::steady_clock::now();
    AblateOptions run = o;
    if (o.data.empty()) run.frames = 0;  // rendered exactly the frames wanted
    job.ablation = RunAblation(datasets, run, log);
    const AblationResult& r = job.ablation;

    WriteFileAtomic(o.out / "ablation.md", AblationToMarkdown(r));
    WriteFileAtomic(o.out / "ablation.json", DumpJson(AblationToJson(r)));
    WriteFileAtomic(o.out / "table2.csv", Table2Csv(r));
    WriteFileAtomic(o.out / "table3.csv", Table3Csv(r));
    WriteFileAtomic(o.out / "sweeps.csv", SweepsCsv(r));
    std::map<std::string, std::string> plots;
    for (const auto& sw : r.sweeps) {
      plots[sw.spec.term] = EncodePng(RenderSweepPlot(sw));
      WriteFileAtomic(o.out / "plots" / SweepPlotName(sw), plots[sw.spec.term]);
    }
    const fs::path report_dir = o.out / "report";
    WriteReportFiles(report_dir, r.base.report);
    if (o.html && !pictures) {
      // The frames index.html shows get their images now (the ablation read none).
      const auto t1 = std::chrono::steady_clock::now();
      RenderShownPictures(o.out / "data", categories, BuiltinSuiteScenes(categories, o.samples_per_pixel),
                          o.frames > 0 ? o.frames : 20, o.seed, r.base_records, o.threads);
      job.render_seconds += SecondsSince(t1);
    }
    if (o.html) WriteAblationHtml(report_dir / "index.html", r, datasets, plots);
    // Complete the marker with what was run (written last: a finished folder).
    marker["protocol_line"] = r.protocol_line;
    marker["provenance"] = r.provenance;
    WriteFileAtomic(o.out / "ablate.json", DumpJson(marker));
    job.ablate_seconds = SecondsSince(t0);
  } catch (...) {
    // Bad input found late (a broken frame, unreadable heads): leave no partial output.
    if (!existed) {
      fs::remove_all(o.out, ec);
    } else {
      for (const auto& e : fs::directory_iterator(o.out, ec)) fs::remove_all(e.path(), ec);
    }
    throw;
  }
  return job;
}

}  // namespace cpsim
