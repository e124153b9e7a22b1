// The files of an ablation (docs/ablation.md, "Files"): the tables as Markdown,
// JSON and CSV, the sweep plots and the HTML page, from an AblationResult
// (pipeline/experiment/ablation.h). Deterministic: the same result gives the
// same bytes.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/json_io.h"
#include "pipeline/experiment/ablation.h"

namespace cpsim {

// Writers (deterministic; docs/ablation.md "Files"). A table holding an AP
// above 1 (duplicates under nearest matching, docs/evaluation.md) says so in
// its note, in the Markdown and the HTML page.
std::string AblationToMarkdown(const AblationResult& r);
OrderedJson AblationToJson(const AblationResult& r);  // "cpsim-ablation", version 1
std::string Table2Csv(const AblationResult& r);       // one row per strategy x category (and mean)
std::string Table3Csv(
    const AblationResult& r);  // one row per dims source x category (and book/laptop/others/mean)
std::string SweepsCsv(const AblationResult& r);  // one row per term x level x series x category (and mean)
// Two panels: AP@0.5 and the sweep's watch metric (mean row) against the level, one curve per series
// (legend: the series name; the base series by its strategy, or "base" when its dims are not predicted).
// Text is ASCII ("deg" for the degree sign: OpenCV's fonts have no other glyphs).
cv::Mat RenderSweepPlot(const AblationSweep& sweep);
// "sweep_<term>.png": the plot's file name under plots/.
std::string SweepPlotName(const AblationSweep& sweep);

// The ablation's index.html: the base configuration's Table I layout, the
// ablation tables, the sweep plots (`plots`: term -> PNG bytes) and the base
// configuration's overlays (frames of `datasets`). Written atomically.
void WriteAblationHtml(const std::filesystem::path& file, const AblationResult& r,
                       const std::vector<DatasetIndex>& datasets,
                       const std::map<std::string, std::string>& plots);

}  // namespace cpsim
