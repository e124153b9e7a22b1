// The console reporter of the cpsim benchmark programs that print a summary
// after the runs: it also records the median (or, without repetitions, the
// only) real time of every benchmark, in milliseconds whatever its unit.
#pragma once

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

namespace cpsim::bench {

class MedianReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      const bool single = run.run_type == Run::RT_Iteration && run.repetitions <= 1;
      if (median || single) {
        const double to_ms = 1e3 / benchmark::GetTimeUnitMultiplier(run.time_unit);
        times_ms_[run.run_name.str()] = run.GetAdjustedRealTime() * to_ms;
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  // Median time (ms) of the benchmark whose name starts with `prefix`; the
  // last such name in sort order when several do; NaN if none ran.
  double Ms(const std::string& prefix) const {
    double found = NAN;
    for (const auto& [name, t] : times_ms_) {
      if (name.rfind(prefix, 0) == 0) found = t;
    }
    return found;
  }

 private:
  std::map<std::string, double> times_ms_;
};

}  // namespace cpsim::bench
