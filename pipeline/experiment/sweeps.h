// Sweeps of the synthetic network's error terms (docs/ablation.md, "Sweeps"):
// one term (a SyntheticNetworkOptions key) at several levels over the base
// heads, every other term unchanged.
#pragma once

#include <string>
#include <vector>

#include "pipeline/experiment/ablation_metrics.h"

namespace cpsim {

// Which curves a sweep draws.
enum class SweepSeries {
  kStrategies,  // every strategy of AblateOptions::strategies, base dims
  kDims,        // lifting, predicted, gt with the base strategy
  kBase,        // the base strategy and dims only
};
std::string SweepSeriesName(SweepSeries s);  // "strategies", "dims", "base"

struct SweepSpec {
  std::string term;            // a SyntheticNetworkOptions key (SyntheticParameterNames())
  std::vector<double> levels;  // parameter values, each in the key's range (checked when applied)
  SweepSeries series = SweepSeries::kStrategies;
  // The second metric plotted next to AP@0.5 (the one the term should move most).
  AblationMetric watch = AblationMetric::kMeanError2d;
  std::string what;  // one line: what the term models and what it should move
};

// The default sweeps: one per error term of the synthetic network (centre
// misses, confidence, centre position, box size, displacement, vertex position,
// vertex dropout, relative dims, yaw flips, false positives, background noise),
// levels from 0 past the "hard" preset; docs/ablation.md lists them.
const std::vector<SweepSpec>& DefaultSweeps();
// The default sweep of `term`, or nullptr.
const SweepSpec* FindDefaultSweep(const std::string& term);
// The default sweep of `spec.term` centred on `centre` (a calibrated value, say):
// levels 0, c/2, c, 3c/2, 2c clipped to the key's range, duplicates dropped;
// the spec unchanged when c is 0. `what` says it is centred.
SweepSpec CentredSweep(const SweepSpec& spec, double centre);
// "TERM=V1,V2,..." (levels ascending, at least 2): a sweep of TERM with those
// levels (series and watch metric of the default sweep of TERM, else
// strategies / mean 2D error). Throws InputError(source, ...) for an unknown
// key, unparsable or non-increasing levels.
SweepSpec ParseSweepSpec(const std::string& text, const std::string& source = "--sweep");

// True for the keys a sweep may vary: the numeric error-model and encoder
// parameters (not seed, reference_truncation, num_classes).
bool IsSweepableKey(const std::string& key);
// Those keys, comma-separated (for messages).
std::string SweepableKeys();

}  // namespace cpsim
