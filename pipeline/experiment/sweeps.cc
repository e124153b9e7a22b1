#include "pipeline/experiment/sweeps.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <sstream>
#include <system_error>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {

std::string SweepSeriesName(SweepSeries s) {
  switch (s) {
    case SweepSeries::kStrategies:
      return "strategies";
    case SweepSeries::kDims:
      return "dims";
    case SweepSeries::kBase:
      return "base";
  }
  return "?";
}

const std::vector<SweepSpec>& DefaultSweeps() {
  using M = AblationMetric;
  static const std::vector<SweepSpec> sweeps = {
      {"miss_base",
       {0, 0.1, 0.2, 0.4, 0.6},
       SweepSeries::kBase,
       M::kRecall,
       "centre misses: objects without a centre peak lower recall and AP"},
      {"score_sigma",
       {0, 0.08, 0.16, 0.25, 0.35},
       SweepSeries::kBase,
       M::kRecall,
       "confidence scatter: peaks fall below the 0.3 keep threshold and the ranking mixes good and bad "
       "poses"},
      {"center_sigma",
       {0, 0.4, 0.8, 1.5, 3},
       SweepSeries::kStrategies,
       M::kMeanError2d,
       "centre peak position: the displacement keypoints move with the integer peak cell"},
      {"wh_sigma",
       {0, 0.08, 0.2, 0.4, 0.8},
       SweepSeries::kStrategies,
       M::kMeanError2d,
       "2D box size: only the box tests of Distance and Disp.+Heatmap (and soft-NMS) read it"},
      {"disp_sigma",
       {0, 0.03, 0.06, 0.1, 0.15},
       SweepSeries::kStrategies,
       M::kMeanError2d,
       "displacement keypoint error (fraction of the box size): Displacement suffers, Heatmap hardly"},
      {"vertex_sigma",
       {0, 0.5, 1, 2, 4},
       SweepSeries::kStrategies,
       M::kMeanError2d,
       "vertex heatmap peak position error (grid cells): Heatmap suffers, Displacement not at all"},
      {"missing_base",
       {0, 0.2, 0.4, 0.6, 0.9},
       SweepSeries::kStrategies,
       M::kRecall,
       "vertex-peak dropout of unflagged corners: Heatmap loses points, Displacement is unchanged"},
      {"dims_sigma",
       {0, 0.08, 0.15, 0.3, 0.5},
       SweepSeries::kDims,
       M::kMeanRelDimsError,
       "relative-dims (scale head) error: predicted dims suffer, ground-truth dims and lifting do not use "
       "it"},
      {"yaw_flip",
       {0, 0.1, 0.25, 0.5, 1},
       SweepSeries::kStrategies,
       M::kApAzimuth15,
       "180-degree yaw confusion of near-square footprints: azimuth errors of 180 degrees"},
      {"fp_rate",
       {0, 0.3, 1, 2, 4},
       SweepSeries::kBase,
       M::kMeanIou,
       "false-positive peaks per frame: lower precision, hence AP"},
      {"heatmap_noise",
       {0, 0.05, 0.1, 0.2, 0.3},
       SweepSeries::kStrategies,
       M::kMeanError2d,
       "background heatmap noise: above the 0.1 vertex threshold, spurious vertex peaks attract Heatmap"},
  };
  return sweeps;
}

const SweepSpec* FindDefaultSweep(const std::string& term) {
  for (const SweepSpec& s : DefaultSweeps()) {
    if (s.term == term) return &s;
  }
  return nullptr;
}

// Keys that may be swept: the numeric error-model and encoder parameters.
bool IsSweepableKey(const std::string& key) {
  if (key == "seed" || key == "reference_truncation" || key == "num_classes") return false;
  for (const auto& n : SyntheticParameterNames()) {
    if (n == key) return true;
  }
  return false;
}

std::string SweepableKeys() {
  std::vector<std::string> keys;
  for (const auto& n : SyntheticParameterNames()) {
    if (IsSweepableKey(n)) keys.push_back(n);
  }
  return Join(keys, ", ");
}

SweepSpec CentredSweep(const SweepSpec& spec, double centre) {
  if (!(centre > 0.0)) return spec;
  SweepSpec out = spec;
  const auto [lo, hi] = SyntheticParameterRange(spec.term);
  out.levels.clear();
  for (double f : {0.0, 0.5, 1.0, 1.5, 2.0}) {
    const double v = std::clamp(f * centre, lo, hi);
    if (out.levels.empty() || v > out.levels.back()) out.levels.push_back(v);
  }
  if (out.levels.size() < 2) return spec;
  out.what += " (centred on the preset's " + FormatShortest(centre) + ")";
  return out;
}

SweepSpec ParseSweepSpec(const std::string& text, const std::string& source) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(source, "'" + text + "'",
                     "TERM=V1,V2,... (a synthetic-network parameter and its levels)");
  }
  const std::string term = text.substr(0, eq);
  if (!IsSweepableKey(term)) {
    throw InputError(source, "'" + text + "'",
                     "a sweepable synthetic-network parameter (" + SweepableKeys() + "), got '" + term + "'");
  }
  SweepSpec spec;
  if (const SweepSpec* d = FindDefaultSweep(term)) {
    spec = *d;
  } else {
    spec.term = term;
    spec.series = SweepSeries::kStrategies;
    spec.watch = AblationMetric::kMeanError2d;
    spec.what = "user sweep of " + term;
  }
  spec.levels.clear();
  std::stringstream list(text.substr(eq + 1));
  for (std::string item; std::getline(list, item, ',');) {
    double v = 0.0;
    const auto r = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || r.ec != std::errc() || r.ptr != item.data() + item.size() || !std::isfinite(v)) {
      throw InputError(source, "'" + text + "'", "numbers separated by commas, got '" + item + "'");
    }
    if (!spec.levels.empty() && !(v > spec.levels.back())) {
      throw InputError(source, "'" + text + "'", "strictly increasing levels");
    }
    spec.levels.push_back(v);
  }
  if (spec.levels.size() < 2) throw InputError(source, "'" + text + "'", "at least 2 levels");
  return spec;
}

}  // namespace cpsim
