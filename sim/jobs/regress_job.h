// `cpsim regress` (docs/report.md, "Golden files"): render the golden file's
// suite (or open the given data), measure every configuration and compare with
// the golden metrics (pipeline/experiment/golden.h).
#pragma once

#include <filesystem>
#include <iosfwd>

#include "pipeline/experiment/golden.h"

namespace cpsim {

struct RegressOptions {
  std::filesystem::path golden;  // golden file
  std::filesystem::path data;    // use this dataset/suite instead of the golden's suite (empty: golden's)
  std::filesystem::path work;  // where the suite is rendered (empty: a temporary folder, removed afterwards)
  int threads = 0;             // output does not depend on it

  void Check() const;
};

// Renders (or opens) the golden's suite, runs every config, and compares with
// the golden metrics. A config without metrics is an InputError (run --update).
RegressionResult RunRegression(const GoldenFile& golden, const RegressOptions& options, std::ostream& log);
// Measures the metrics of `golden` (same suite and configs) without comparing.
GoldenFile MeasureGolden(const GoldenFile& golden, const RegressOptions& options, std::ostream& log);

}  // namespace cpsim
