#include "sim/cli/ablate_job.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/heads/synthetic_network.h"
#include "sim/cli/report_html.h"
#include "sim/cli/run_job.h"
#include "sim/cli/viz.h"
#include "sim/scene/categories.h"
#include "sim/scene/scene_spec.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

// ---------------------------------------------------------------------------
// Metrics.

const char* AblationMetricName(AblationMetric m) {
  switch (m) {
    case AblationMetric::kApIou50:
      return "ap_iou_50";
    case AblationMetric::kMeanError2d:
      return "mean_error_2d";
    case AblationMetric::kApAzimuth15:
      return "ap_azimuth_15";
    case AblationMetric::kApElevation10:
      return "ap_elevation_10";
    case AblationMetric::kMeanIou:
      return "mean_iou";
    case AblationMetric::kMeanRelDimsError:
      return "mean_rel_dims_error";
    case AblationMetric::kRecall:
      return "recall";
  }
  return "?";
}

const char* AblationMetricLabel(AblationMetric m) {
  switch (m) {
    case AblationMetric::kApIou50:
      return "AP@0.5 3D IoU";
    case AblationMetric::kMeanError2d:
      return "mean 2D error";
    case AblationMetric::kApAzimuth15:
      return "AP@15° azimuth";
    case AblationMetric::kApElevation10:
      return "AP@10° elevation";
    case AblationMetric::kMeanIou:
      return "mean 3D IoU";
    case AblationMetric::kMeanRelDimsError:
      return "mean rel. dims error";
    case AblationMetric::kRecall:
      return "recall";
  }
  return "?";
}

namespace {

constexpr std::array<AblationMetric, kNumAblationMetrics> kAllMetrics = {
    AblationMetric::kApIou50,       AblationMetric::kMeanError2d, AblationMetric::kApAzimuth15,
    AblationMetric::kApElevation10, AblationMetric::kMeanIou,     AblationMetric::kMeanRelDimsError,
    AblationMetric::kRecall};

// Shortest text that reads back to the same double ("0.03", "1e-05").
std::string ShortNum(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string Fixed(const std::optional<double>& v, int digits = 4) { return FormatValue(v, digits); }

std::string Join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

std::string StrategyTitle(Strategy s) {
  switch (s) {
    case Strategy::kDisplacement:
      return "Displacement";
    case Strategy::kHeatmap:
      return "Heatmap";
    case Strategy::kDistance:
      return "Distance";
    case Strategy::kSampling:
      return "Sampling";
    case Strategy::kDispHeatmap:
      return "Disp.+Heatmap";
  }
  return "?";
}

std::string DimsTitle(DimsSource d) {
  switch (d) {
    case DimsSource::kLifting:
      return "Keypoint lifting (no dims)";
    case DimsSource::kPredicted:
      return "Predicted dims";
    case DimsSource::kGroundTruth:
      return "Ground-truth dims";
  }
  return "?";
}

// Paper values (docs/reference.md#published-numbers).
std::optional<double> PaperTable2(Strategy s) {
  switch (s) {
    case Strategy::kDisplacement:
      return 0.7134;
    case Strategy::kHeatmap:
      return 0.6951;
    case Strategy::kDistance:
      return 0.7117;
    case Strategy::kSampling:
      return 0.7170;
    case Strategy::kDispHeatmap:
      return 0.7218;
  }
  return std::nullopt;
}

const std::vector<DimsSource> kTable3Dims = {DimsSource::kLifting, DimsSource::kPredicted,
                                             DimsSource::kGroundTruth};

}  // namespace

AblationMetric ParseAblationMetric(const std::string& name, const std::string& source,
                                   const std::string& key) {
  for (AblationMetric m : kAllMetrics) {
    if (name == AblationMetricName(m)) return m;
  }
  std::vector<std::string> names;
  for (AblationMetric m : kAllMetrics) names.emplace_back(AblationMetricName(m));
  throw InputError(source, key, "one of " + Join(names, ", ") + ", got '" + name + "'");
}

const AblationMetrics* AblationConfigResult::Category(const std::string& name) const {
  for (size_t i = 0; i < categories.size(); ++i) {
    if (categories[i] == name) return &per_category[i];
  }
  return nullptr;
}

// ---------------------------------------------------------------------------
// Sweeps.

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

namespace {

// Keys that may be swept: the numeric error-model and encoder parameters.
bool SweepableKey(const std::string& key) {
  if (key == "seed" || key == "reference_truncation" || key == "num_classes") return false;
  for (const auto& n : SyntheticParameterNames()) {
    if (n == key) return true;
  }
  return false;
}

std::string SweepableKeys() {
  std::vector<std::string> keys;
  for (const auto& n : SyntheticParameterNames()) {
    if (SweepableKey(n)) keys.push_back(n);
  }
  return Join(keys, ", ");
}

}  // namespace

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
  out.what += " (centred on the preset's " + ShortNum(centre) + ")";
  return out;
}

SweepSpec ParseSweepSpec(const std::string& text, const std::string& source) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(source, "'" + text + "'",
                     "TERM=V1,V2,... (a synthetic-network parameter and its levels)");
  }
  const std::string term = text.substr(0, eq);
  if (!SweepableKey(term)) {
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

// ---------------------------------------------------------------------------
// Options.

InferOptions DefaultAblationInfer() {
  InferOptions o;
  o.heads = ParseHeadSourceSpec("synthetic:typical");
  return o;
}

void AblateOptions::Check() const {
  if (frames < 0 || frames > 100000) throw InputError("--frames", "", "frames per category in [1, 100000]");
  if (samples_per_pixel < 0 || samples_per_pixel > 4096) {
    throw InputError("--spp", "", "samples per pixel in [1, 4096] (0 = the scenes' own)");
  }
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
  infer.Check();
  eval.Check();
  if (!infer.dump_heads.empty()) throw InputError("--dump-heads", "", "no head dump in an ablation");
  if (strategies.empty()) throw InputError("--strategies", "", "at least one decoding strategy");
  std::set<Strategy> seen;
  for (Strategy s : strategies) {
    if (!seen.insert(s).second)
      throw InputError("--strategies", "", "each strategy once, got " + StrategyName(s) + " twice");
  }
  std::set<std::string> terms;
  for (const SweepSpec& s : sweep_specs) {
    if (!SweepableKey(s.term)) {
      throw InputError("--sweep", "'" + s.term + "'",
                       "a sweepable synthetic-network parameter (" + SweepableKeys() + ")");
    }
    if (!terms.insert(s.term).second) throw InputError("--sweep", "'" + s.term + "'", "each term once");
    if (s.levels.size() < 2) throw InputError("--sweep", "'" + s.term + "'", "at least 2 levels");
    for (double level : s.levels) {  // each level within the key's range
      SyntheticNetworkOptions check;
      ApplySyntheticOverrides(s.term + "=" + ShortNum(level), &check, "--sweep " + s.term);
    }
  }
  if (!table2 && !table3 && !sweeps)
    throw InputError("--grids", "", "at least one of table2, table3, sweeps");
}

// ---------------------------------------------------------------------------
// The engine.

namespace {

// Returns the same heads for every request: lets InferDatasets decode one
// frame's heads with several strategies and dims sources.
class FixedHeadsSource : public HeadSource {
 public:
  explicit FixedHeadsSource(const Heads* heads) : heads_(heads) {}
  Heads Produce(const HeadRequest&) const override { return *heads_; }
  OrderedJson Info() const override {
    OrderedJson j;
    j["spec"] = "fixed";
    return j;
  }

 private:
  const Heads* heads_;
};

struct FrameRef {
  const DatasetIndex* dataset = nullptr;
  long long frame_index = 0;
  DatasetIndex single;  // the dataset restricted to this frame (InferDatasets input)
};

struct ConfigSlot {
  size_t variant = 0;
  Strategy strategy = Strategy::kDispHeatmap;
  DimsSource dims = DimsSource::kPredicted;
  AblationConfigResult result;
  bool done = false;
};

struct HeadsVariant {
  std::string key;        // canonical parameters
  std::string label;      // heads label for tables
  std::string overrides;  // synthetic overrides applied
  InferOptions infer;     // heads spec and options
  std::vector<size_t> slots;
};

// Canonical description of the heads an InferOptions produces (equal strings,
// equal heads).
std::string HeadsKey(const InferOptions& io) {
  const HeadSourceOptions& h = io.head_options;
  std::string key = std::to_string(h.input_width) + "x" + std::to_string(h.input_height) + "|" +
                    ResizeModeName(h.resize) + "|";
  if (io.heads.kind == HeadSourceSpec::Kind::kSynthetic) {
    const SyntheticNetworkOptions s = SyntheticOptionsFor(io.heads, h);  // preset or preset file
    return key + "synthetic|" + s.ToOverrideString();
  }
  return key + io.heads.ToString() + "|" + std::to_string(h.oracle.reference_truncation) + "|" +
         ShortNum(h.oracle.min_overlap) + "|" + std::to_string(h.oracle.fill_radius) + "|" +
         std::to_string(h.oracle.num_classes) + "|" +
         (io.heads.kind == HeadSourceSpec::Kind::kOracle ? "" : h.synthetic_overrides);
}

std::optional<double> Mean(const std::vector<std::optional<double>>& values) {
  double sum = 0.0;
  int n = 0;
  for (const auto& v : values) {
    if (v) {
      sum += *v;
      ++n;
    }
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

AblationMetrics MetricsOf(const CategoryReport& c, std::optional<double> recall) {
  AblationMetrics m;
  m.values[static_cast<size_t>(AblationMetric::kApIou50)] = c.ApIou50();
  m.values[static_cast<size_t>(AblationMetric::kMeanError2d)] = c.MeanError2d();
  m.values[static_cast<size_t>(AblationMetric::kApAzimuth15)] = c.ApAzimuth15();
  m.values[static_cast<size_t>(AblationMetric::kApElevation10)] = c.ApElevation10();
  m.values[static_cast<size_t>(AblationMetric::kMeanIou)] = c.metrics[kMetricIou].mean;
  m.values[static_cast<size_t>(AblationMetric::kMeanRelDimsError)] = c.metrics[kMetricRelDims].mean;
  m.values[static_cast<size_t>(AblationMetric::kRecall)] = recall;
  m.gt = c.gt_denominator;
  m.evaluated = c.predictions.evaluated;
  m.matched = c.predictions.matched;
  m.pose_failed = c.predictions.pose_failed;
  return m;
}

// Evaluates one configuration's predictions (frame order) against the ground truth.
AblationConfigResult EvaluateConfig(const std::vector<FrameAnnotation>& gts,
                                    const std::vector<FramePrediction>& predictions, const EvalOptions& eval,
                                    RecordSet* records_out) {
  Evaluator ev(eval);
  std::ostringstream records;
  ev.SetRecordsOutput(&records);
  for (size_t n = 0; n < gts.size(); ++n) ev.AddFrame(gts[n], predictions[n]);
  AblationConfigResult r;
  r.report = ev.Finish();
  if (records_out != nullptr) *records_out = ev.records();
  // Recall: distinct (frame, category, GT instance) with a matched prediction.
  std::map<std::string, std::set<std::pair<long long, long long>>> hit;
  std::istringstream lines(records.str());
  long line_number = 0;
  for (std::string line; std::getline(lines, line);) {
    ++line_number;
    if (line_number == 1 || line.find("\"prediction\"") == std::string::npos) continue;
    const Json j = ParseJsonLine(line, "records", line_number);
    if (j.value("type", "") != "prediction" || j.value("outcome", "") != "matched") continue;
    hit[j.at("category").get<std::string>()].insert(
        {j.at("frame_seq").get<long long>(), j.at("gt_instance_id").get<long long>()});
  }
  std::vector<std::optional<double>> recalls;
  for (const CategoryReport& c : r.report.categories) {
    std::optional<double> recall;
    if (c.gt_denominator > 0) {
      const auto it = hit.find(c.category);
      recall = static_cast<double>(it == hit.end() ? 0 : it->second.size()) /
               static_cast<double>(c.gt_denominator);
    }
    recalls.push_back(recall);
    r.categories.push_back(c.category);
    r.per_category.push_back(MetricsOf(c, recall));
  }
  r.mean = MetricsOf(r.report.mean, Mean(recalls));
  return r;
}

class Planner {
 public:
  Planner(const AblateOptions& o) : o_(o) {}

  // The slot of (heads variant of `infer` with extra overrides, strategy, dims).
  size_t Slot(const std::string& extra_override, const std::string& label_suffix, Strategy s, DimsSource d) {
    InferOptions io = o_.infer;
    std::string overrides = io.head_options.synthetic_overrides;
    if (!extra_override.empty()) {
      CPSIM_CHECK(io.heads.kind == HeadSourceSpec::Kind::kSynthetic, "sweeps need synthetic heads");
      overrides += (overrides.empty() ? "" : ",") + extra_override;
    }
    io.head_options.synthetic_overrides = overrides;
    const std::string hkey = HeadsKey(io);
    size_t v = 0;
    const auto it = variant_index_.find(hkey);
    if (it == variant_index_.end()) {
      v = variants_.size();
      variant_index_[hkey] = v;
      HeadsVariant hv;
      hv.key = hkey;
      hv.label = o_.infer.heads.ToString() + label_suffix;
      hv.overrides = overrides;
      hv.infer = io;
      variants_.push_back(std::move(hv));
    } else {
      v = it->second;
    }
    const std::string ckey = hkey + "#" + StrategyName(s) + "#" + DimsSourceName(d);
    const auto c = slot_index_.find(ckey);
    if (c != slot_index_.end()) return c->second;
    const size_t slot = slots_.size();
    slot_index_[ckey] = slot;
    ConfigSlot cs;
    cs.variant = v;
    cs.strategy = s;
    cs.dims = d;
    cs.result.heads = variants_[v].label;
    cs.result.overrides = overrides;
    cs.result.strategy = s;
    cs.result.dims = d;
    slots_.push_back(std::move(cs));
    variants_[v].slots.push_back(slot);
    return slot;
  }

  std::vector<HeadsVariant>& variants() { return variants_; }
  std::vector<ConfigSlot>& slots() { return slots_; }

 private:
  const AblateOptions& o_;
  std::vector<HeadsVariant> variants_;
  std::map<std::string, size_t> variant_index_;
  std::vector<ConfigSlot> slots_;
  std::map<std::string, size_t> slot_index_;
};

std::string DataLine(const std::vector<DatasetIndex>& datasets, const std::vector<FrameRef>& frames) {
  std::set<unsigned long long> seeds;
  std::map<std::string, long long> per_category;
  for (const auto& d : datasets) seeds.insert(d.manifest.seed);
  for (const auto& f : frames) ++per_category[f.dataset->manifest.category];
  std::set<long long> counts;
  for (const auto& [c, n] : per_category) counts.insert(n);
  std::string line =
      seeds.size() == 1 ? "data seed " + std::to_string(*seeds.begin()) : "data seeds per dataset";
  if (counts.size() == 1) {
    line += ", " + std::to_string(*counts.begin()) + " frames per category";
  } else {
    line +=
        ", frames per category " + std::to_string(*counts.begin()) + ".." + std::to_string(*counts.rbegin());
  }
  line += " (" + std::to_string(frames.size()) + " frames, " + std::to_string(per_category.size()) +
          " categories)";
  return line;
}

}  // namespace

AblationResult RunAblation(const std::vector<DatasetIndex>& datasets, const AblateOptions& o,
                           std::ostream& log) {
  o.Check();
  if (datasets.empty())
    throw InputError(o.data.empty() ? "--data" : o.data.string(), "", "at least one dataset");
  // Frames, in dataset and frame order (the --frames limit applies per dataset).
  std::vector<FrameRef> frames;
  for (const auto& ds : datasets) {
    long long taken = 0;
    for (long long i : ds.frames) {
      if (o.frames > 0 && taken >= o.frames) break;
      FrameRef f;
      f.dataset = &ds;
      f.frame_index = i;
      f.single = ds;
      f.single.frames = {i};
      frames.push_back(std::move(f));
      ++taken;
    }
  }
  if (frames.empty()) throw InputError(datasets.front().root.string(), "", "a dataset with frames");
  std::vector<FrameAnnotation> gts(frames.size());
  ParallelFor(static_cast<long long>(frames.size()), o.threads, [&](long long n) {
    gts[static_cast<size_t>(n)] =
        frames[static_cast<size_t>(n)].dataset->ReadFrame(frames[static_cast<size_t>(n)].frame_index);
  });

  // Plan: every configuration the grids need, deduplicated.
  AblateOptions opts = o;
  const bool synthetic = o.infer.heads.kind == HeadSourceSpec::Kind::kSynthetic;
  const bool oracle = o.infer.heads.kind == HeadSourceSpec::Kind::kOracle;
  Planner plan(opts);
  const Strategy base_s = o.infer.decode.strategy;
  const DimsSource base_d = o.infer.pose.dims_source;
  const size_t base_slot = plan.Slot("", "", base_s, base_d);
  std::vector<size_t> t2_slots, t3_slots;
  if (o.table2) {
    for (Strategy s : o.strategies) t2_slots.push_back(plan.Slot("", "", s, base_d));
  }
  if (o.table3) {
    for (DimsSource d : kTable3Dims) t3_slots.push_back(plan.Slot("", "", base_s, d));
  }
  AblationResult result;
  // Sweeps over "oracle" heads use synthetic:oracle, which is the oracle encoder bit for bit.
  struct SweepPlan {
    SweepSpec spec;
    std::vector<std::string> series;
    std::vector<std::vector<size_t>> slots;  // [level][series]
  };
  std::vector<SweepPlan> sweep_plans;
  if (o.sweeps && !o.sweep_specs.empty()) {
    if (!synthetic && !oracle) {
      result.sweeps_note = "Sweeps need synthetic (or oracle) heads; the heads are " +
                           o.infer.heads.ToString() + ", so no sweep was run.";
    } else {
      if (oracle) {
        opts.infer.heads = ParseHeadSourceSpec("synthetic:oracle");
        opts.infer.head_options.synthetic_overrides = "";
      }
      for (const SweepSpec& spec : o.sweep_specs) {
        SweepPlan sp;
        sp.spec = spec;
        std::vector<std::pair<Strategy, DimsSource>> series;
        switch (spec.series) {
          case SweepSeries::kStrategies:
            for (Strategy s : o.strategies) {
              series.emplace_back(s, base_d);
              sp.series.push_back(StrategyName(s));
            }
            break;
          case SweepSeries::kDims:
            for (DimsSource d : kTable3Dims) {
              series.emplace_back(base_s, d);
              sp.series.push_back(DimsSourceName(d));
            }
            break;
          case SweepSeries::kBase:
            series.emplace_back(base_s, base_d);
            sp.series.push_back(StrategyName(base_s) + "/" + DimsSourceName(base_d));
            break;
        }
        for (double level : spec.levels) {
          const std::string ov = spec.term + "=" + ShortNum(level);
          // Validate the level now (range of the key).
          SyntheticNetworkOptions check;
          ApplySyntheticOverrides(ov, &check, "--sweep " + spec.term);
          std::vector<size_t> row;
          for (const auto& [s, d] : series) row.push_back(plan.Slot(ov, " + " + ov, s, d));
          sp.slots.push_back(std::move(row));
        }
        sweep_plans.push_back(std::move(sp));
      }
    }
  }

  // Execute: heads once per variant and frame; every slot of the variant decodes them.
  std::vector<HeadsVariant>& variants = plan.variants();
  std::vector<ConfigSlot>& slots = plan.slots();
  for (size_t v = 0; v < variants.size(); ++v) {
    const HeadsVariant& hv = variants[v];
    log << "cpsim ablate: [" << (v + 1) << "/" << variants.size() << "] heads " << hv.label << ": "
        << hv.slots.size() << " configuration" << (hv.slots.size() == 1 ? "" : "s") << "\n";
    const std::unique_ptr<HeadSource> source = MakeHeadSource(hv.infer.heads, hv.infer.head_options);
    std::vector<std::vector<FramePrediction>> preds(hv.slots.size(),
                                                    std::vector<FramePrediction>(frames.size()));
    std::vector<InferOptions> slot_options;
    for (size_t k = 0; k < hv.slots.size(); ++k) {
      InferOptions io = hv.infer;
      io.decode.strategy = slots[hv.slots[k]].strategy;
      io.pose.dims_source = slots[hv.slots[k]].dims;
      io.threads = 1;
      io.Check();
      slot_options.push_back(io);
    }
    ParallelFor(static_cast<long long>(frames.size()), o.threads, [&](long long n) {
      const FrameRef& f = frames[static_cast<size_t>(n)];
      HeadRequest request;
      request.annotation = &gts[static_cast<size_t>(n)];
      request.dataset = f.dataset->manifest.scene;
      request.frame_index = f.frame_index;
      cv::Mat image;
      if (source->NeedsImage()) {
        image = ReadFrameRgb(f.dataset->root, gts[static_cast<size_t>(n)]);
        request.image_bgr = &image;
      }
      const Heads heads = source->Produce(request);
      const FixedHeadsSource fixed(&heads);
      const std::vector<DatasetIndex> one = {f.single};
      for (size_t k = 0; k < hv.slots.size(); ++k) {
        std::vector<FramePrediction> out = InferDatasets(one, fixed, slot_options[k]);
        preds[k][static_cast<size_t>(n)] = std::move(out.front());
      }
    });
    ParallelFor(static_cast<long long>(hv.slots.size()), o.threads, [&](long long k) {
      ConfigSlot& cs = slots[hv.slots[static_cast<size_t>(k)]];
      const bool is_base = hv.slots[static_cast<size_t>(k)] == base_slot;
      AblationConfigResult r = EvaluateConfig(gts, preds[static_cast<size_t>(k)], o.eval,
                                              is_base ? &result.base_records : nullptr);
      r.heads = cs.result.heads;
      r.overrides = cs.result.overrides;
      r.strategy = cs.strategy;
      r.dims = cs.dims;
      cs.result = std::move(r);
      cs.done = true;
    });
    for (size_t k = 0; k < hv.slots.size(); ++k) {
      if (hv.slots[k] == base_slot) result.base_predictions = std::move(preds[k]);
    }
  }

  // Assemble.
  result.base = slots[base_slot].result;
  result.categories = result.base.categories;
  for (size_t s : t2_slots) result.table2.push_back(slots[s].result);
  for (size_t s : t3_slots) result.table3.push_back(slots[s].result);
  for (const SweepPlan& sp : sweep_plans) {
    AblationSweep sw;
    sw.spec = sp.spec;
    sw.series = sp.series;
    for (const auto& row : sp.slots) {
      std::vector<AblationConfigResult> runs;
      for (size_t s : row) runs.push_back(slots[s].result);
      sw.runs.push_back(std::move(runs));
    }
    result.sweeps.push_back(std::move(sw));
  }
  result.heads_variants = static_cast<long long>(variants.size());
  result.configurations = static_cast<long long>(slots.size());

  const std::string data_line = DataLine(datasets, frames);
  result.protocol_line = ProtocolLine(o.eval, o.infer, data_line, /*with_pipeline=*/false);
  OrderedJson& p = result.provenance;
  p["cpsim"] = kCpsimVersion;
  p["protocol"] = ProtocolName(o.eval.protocol);
  p["eval_options"] = o.eval.ToJson();
  p["base"] = o.infer.ToJson();
  p["data"] = o.data.empty() ? std::string("rendered: data/") : o.data.string();
  OrderedJson ds_list = OrderedJson::array();
  std::map<std::string, long long> frames_per_dataset;
  for (const auto& f : frames) ++frames_per_dataset[f.dataset->manifest.scene];
  for (const auto& d : datasets) {
    OrderedJson j;
    j["scene"] = d.manifest.scene;
    j["category"] = d.manifest.category;
    j["seed"] = d.manifest.seed;
    j["frames_used"] = frames_per_dataset[d.manifest.scene];
    ds_list.push_back(j);
  }
  p["datasets"] = ds_list;
  p["frames"] = static_cast<long long>(frames.size());
  p["data_line"] = data_line;
  p["strategies"] = OrderedJson::array();
  for (Strategy s : o.strategies) p["strategies"].push_back(StrategyName(s));
  p["grids"] = OrderedJson::array();
  if (o.table2) p["grids"].push_back("table2");
  if (o.table3) p["grids"].push_back("table3");
  if (o.sweeps) p["grids"].push_back("sweeps");
  p["heads_variants"] = result.heads_variants;
  p["configurations"] = result.configurations;
  return result;
}

// ---------------------------------------------------------------------------
// Writers.

std::array<std::optional<double>, 4> Table3Columns(const AblationConfigResult& r, AblationMetric m) {
  std::array<std::optional<double>, 4> out{};
  std::vector<std::optional<double>> others, all;
  for (size_t i = 0; i < r.categories.size(); ++i) {
    const std::optional<double> v = r.per_category[i].Get(m);
    if (r.categories[i] == "book") {
      out[0] = v;
    } else if (r.categories[i] == "laptop") {
      out[1] = v;
    } else {
      others.push_back(v);
    }
    all.push_back(v);
  }
  out[2] = Mean(others);
  out[3] = Mean(all);
  return out;
}

namespace {

std::string MarkdownRow(const std::vector<std::string>& cells) {
  std::string s = "|";
  for (const auto& c : cells) s += " " + c + " |";
  return s + "\n";
}

std::string MarkdownRule(size_t n) {
  std::string s = "|";
  for (size_t i = 0; i < n; ++i) s += "---|";
  return s + "\n";
}

std::vector<std::string> HeadlineCells(const AblationMetrics& m) {
  std::vector<std::string> cells;
  for (AblationMetric k : kAllMetrics) cells.push_back(Fixed(m.Get(k)));
  return cells;
}

std::vector<std::string> HeadlineHeader() {
  std::vector<std::string> h;
  for (AblationMetric k : kAllMetrics) h.emplace_back(AblationMetricLabel(k));
  return h;
}

std::string SeriesTitle(const AblationSweep& sw, size_t series) {
  const AblationConfigResult& r = sw.runs.front()[series];
  switch (sw.spec.series) {
    case SweepSeries::kStrategies:
      return StrategyTitle(r.strategy);
    case SweepSeries::kDims:
      return DimsTitle(r.dims);
    case SweepSeries::kBase:
      return StrategyTitle(r.strategy) + ", " + DimsSourceName(r.dims) + " dims";
  }
  return "?";
}

// The tables of the ablation, shared by the Markdown and HTML writers.
struct TableText {
  std::string id, caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string note;
};

// Whether any AP of `c` (any category or the mean) exceeds 1.
bool ApAboveOne(const AblationConfigResult& c) {
  auto above = [](const AblationMetrics& m) {
    for (AblationMetric k :
         {AblationMetric::kApIou50, AblationMetric::kApAzimuth15, AblationMetric::kApElevation10}) {
      if (m.Get(k).value_or(0.0) > 1.0) return true;
    }
    return false;
  };
  if (above(c.mean)) return true;
  for (const auto& m : c.per_category) {
    if (above(m)) return true;
  }
  return false;
}

bool AnyApAboveOne(const std::vector<AblationConfigResult>& configs) {
  for (const auto& c : configs) {
    if (ApAboveOne(c)) return true;
  }
  return false;
}

// Appended to the note of a table holding an AP above 1.
const char kApAboveOneNote[] =
    " Some AP values exceed 1: under nearest matching (protocols centerpose and objectron) every duplicate "
    "detection of a GT counts as a true positive, so recall and AP can exceed 1 (docs/evaluation.md, "
    "\"Average precision\"); the strict protocol counts duplicates as false positives.";

std::vector<TableText> AblationTables(const AblationResult& r) {
  std::vector<TableText> tables;
  if (!r.table2.empty()) {
    TableText t;
    t.id = "table-ii";
    t.caption = "Table II: decoding strategies, AP@0.5 3D IoU per category";
    t.header = {"strategy"};
    for (const auto& c : r.categories) t.header.push_back(c);
    t.header.push_back("mean");
    t.header.push_back("paper mean");
    for (const auto& c : r.table2) {
      std::vector<std::string> row = {StrategyTitle(c.strategy)};
      for (const auto& cat : r.categories) {
        const AblationMetrics* m = c.Category(cat);
        row.push_back(Fixed(m ? m->Get(AblationMetric::kApIou50) : std::nullopt));
      }
      row.push_back(Fixed(c.mean.Get(AblationMetric::kApIou50)));
      row.push_back(Fixed(PaperTable2(c.strategy)));
      t.rows.push_back(std::move(row));
    }
    t.note = r.protocol_line + ". Rows: decoding strategies; dims " + DimsSourceName(r.table2.front().dims) +
             ". Paper mean: CenterPose Table II on Objectron (arXiv 2109.06161).";
    if (AnyApAboveOne(r.table2)) t.note += kApAboveOneNote;
    tables.push_back(std::move(t));

    TableText h;
    h.id = "table-ii-headline";
    h.caption = "Table II: every headline metric (mean over categories)";
    h.header = {"strategy"};
    for (const auto& x : HeadlineHeader()) h.header.push_back(x);
    h.header.push_back("pose failed");
    for (const auto& c : r.table2) {
      std::vector<std::string> row = {StrategyTitle(c.strategy)};
      for (const auto& x : HeadlineCells(c.mean)) row.push_back(x);
      row.push_back(std::to_string(c.mean.pose_failed) + "/" + std::to_string(c.mean.evaluated));
      h.rows.push_back(std::move(row));
    }
    h.note = r.protocol_line + ". Rows: decoding strategies; dims " + DimsSourceName(r.table2.front().dims) +
             ". Recall: GT with at least one matched prediction whose pose is ok.";
    if (AnyApAboveOne(r.table2)) h.note += kApAboveOneNote;
    tables.push_back(std::move(h));
  }
  if (!r.table3.empty()) {
    TableText t;
    t.id = "table-iii";
    t.caption = "Table III: dims source (paper columns)";
    t.header = {"method",      "dim. error book", "dim. error laptop", "dim. error others", "dim. error mean",
                "AP@0.5 book", "AP@0.5 laptop",   "AP@0.5 others",     "AP@0.5 mean"};
    for (const auto& c : r.table3) {
      std::vector<std::string> row = {DimsTitle(c.dims)};
      for (const auto& v : Table3Columns(c, AblationMetric::kMeanRelDimsError)) row.push_back(Fixed(v));
      for (const auto& v : Table3Columns(c, AblationMetric::kApIou50)) row.push_back(Fixed(v));
      t.rows.push_back(std::move(row));
    }
    t.rows.push_back(
        {"paper: keypoint lifting", "n/a", "n/a", "n/a", "n/a", "0.3999", "0.5159", "0.6540", "0.6104"});
    t.rows.push_back({"paper: predicted dims (convGRU)", "0.7440", "0.6799", "0.2475", "0.3507", "0.5565",
                      "0.6766", "0.7519", "0.7218"});
    t.rows.push_back(
        {"paper: ground-truth dims", "n/a", "n/a", "n/a", "n/a", "0.6955", "0.6942", "0.7907", "0.7694"});
    t.note =
        r.protocol_line + ". Rows: dims sources; strategy " + StrategyName(r.table3.front().strategy) +
        ". Dim. error: mean relative-dims error over matched predictions (sum over axes of |r_pred - r_gt| / "
        "r_gt). Others: mean over the categories present other than book and laptop; mean: over all present. "
        "Paper rows: CenterPose Table III on Objectron (arXiv 2109.06161).";
    if (AnyApAboveOne(r.table3)) t.note += kApAboveOneNote;
    tables.push_back(std::move(t));

    TableText pc;
    pc.id = "table-iii-categories";
    pc.caption = "Table III per category: AP@0.5 3D IoU and mean rel. dims error";
    pc.header = {"method", "metric"};
    for (const auto& c : r.categories) pc.header.push_back(c);
    pc.header.push_back("mean");
    for (const auto& c : r.table3) {
      for (AblationMetric m : {AblationMetric::kApIou50, AblationMetric::kMeanRelDimsError}) {
        std::vector<std::string> row = {DimsTitle(c.dims), AblationMetricLabel(m)};
        for (const auto& cat : r.categories) {
          const AblationMetrics* x = c.Category(cat);
          row.push_back(Fixed(x ? x->Get(m) : std::nullopt));
        }
        row.push_back(Fixed(c.mean.Get(m)));
        pc.rows.push_back(std::move(row));
      }
    }
    pc.note =
        r.protocol_line + ". Rows: dims sources; strategy " + StrategyName(r.table3.front().strategy) + ".";
    if (AnyApAboveOne(r.table3)) pc.note += kApAboveOneNote;
    tables.push_back(std::move(pc));
  }
  for (const AblationSweep& sw : r.sweeps) {
    TableText t;
    t.id = "sweep-" + sw.spec.term;
    for (char& ch : t.id) {
      if (ch == '_') ch = '-';
    }
    t.caption = "Sweep of " + sw.spec.term + ": " + sw.spec.what;
    t.header = {sw.spec.term, "series"};
    for (const auto& x : HeadlineHeader()) t.header.push_back(x);
    for (size_t l = 0; l < sw.spec.levels.size(); ++l) {
      for (size_t s = 0; s < sw.series.size(); ++s) {
        std::vector<std::string> row = {ShortNum(sw.spec.levels[l]), SeriesTitle(sw, s)};
        for (const auto& x : HeadlineCells(sw.runs[l][s].mean)) row.push_back(x);
        t.rows.push_back(std::move(row));
      }
    }
    t.note = r.protocol_line + ". Series: " +
             (sw.spec.series == SweepSeries::kStrategies
                  ? "decoding strategies, dims " + DimsSourceName(r.base.dims)
              : sw.spec.series == SweepSeries::kDims
                  ? "dims sources, strategy " + StrategyName(r.base.strategy)
                  : "the base configuration (strategy " + StrategyName(r.base.strategy) + ", dims " +
                        DimsSourceName(r.base.dims) + ")") +
             "; every other synthetic-network parameter as in the base heads. Values: mean over categories.";
    for (const auto& row : sw.runs) {
      if (AnyApAboveOne(row)) {
        t.note += kApAboveOneNote;
        break;
      }
    }
    tables.push_back(std::move(t));
  }
  return tables;
}

std::string SweepPlotName(const AblationSweep& sw) { return "sweep_" + sw.spec.term + ".png"; }

}  // namespace

std::string AblationToMarkdown(const AblationResult& r) {
  std::ostringstream os;
  os << "# cpsim ablation\n\n" << r.protocol_line << ".\n\n";
  os << "Base configuration: heads " << r.base.heads << ", strategy " << StrategyName(r.base.strategy)
     << ", dims " << DimsSourceName(r.base.dims) << ". " << r.heads_variants << " heads variants, "
     << r.configurations
     << " configurations evaluated. Definitions: docs/ablation.md, docs/evaluation.md.\n\n";
  const std::vector<TableText> tables = AblationTables(r);
  size_t sweep_idx = 0;
  for (const TableText& t : tables) {
    os << "## " << t.caption << "\n\n" << t.note << "\n\n";
    os << MarkdownRow(t.header) << MarkdownRule(t.header.size());
    for (const auto& row : t.rows) os << MarkdownRow(row);
    os << "\n";
    if (t.id.rfind("sweep-", 0) == 0 && sweep_idx < r.sweeps.size()) {
      os << "![" << r.sweeps[sweep_idx].spec.term << "](plots/" << SweepPlotName(r.sweeps[sweep_idx])
         << ")\n\n";
      ++sweep_idx;
    }
  }
  if (!r.sweeps_note.empty()) os << "**Sweeps:** " << r.sweeps_note << "\n\n";
  return os.str();
}

namespace {

OrderedJson OptJson(const std::optional<double>& v) { return v ? OrderedJson(*v) : OrderedJson(nullptr); }

OrderedJson MetricsJson(const AblationMetrics& m) {
  OrderedJson j;
  for (AblationMetric k : kAllMetrics) j[AblationMetricName(k)] = OptJson(m.Get(k));
  j["gt"] = m.gt;
  j["evaluated"] = m.evaluated;
  j["matched"] = m.matched;
  j["pose_failed"] = m.pose_failed;
  return j;
}

OrderedJson ConfigJson(const AblationConfigResult& c) {
  OrderedJson j;
  j["heads"] = c.heads;
  j["overrides"] = c.overrides;
  j["strategy"] = StrategyName(c.strategy);
  j["dims"] = DimsSourceName(c.dims);
  OrderedJson m;
  for (size_t i = 0; i < c.categories.size(); ++i) m[c.categories[i]] = MetricsJson(c.per_category[i]);
  m["mean"] = MetricsJson(c.mean);
  j["metrics"] = m;
  return j;
}

}  // namespace

OrderedJson AblationToJson(const AblationResult& r) {
  OrderedJson j;
  j["format"] = "cpsim-ablation";
  j["version"] = 1;
  j["protocol_line"] = r.protocol_line;
  j["provenance"] = r.provenance;
  j["categories"] = r.categories;
  j["table2"] = OrderedJson::array();
  for (const auto& c : r.table2) j["table2"].push_back(ConfigJson(c));
  j["table3"] = OrderedJson::array();
  for (const auto& c : r.table3) {
    OrderedJson cj = ConfigJson(c);
    OrderedJson cols;
    for (AblationMetric m : {AblationMetric::kMeanRelDimsError, AblationMetric::kApIou50}) {
      const auto v = Table3Columns(c, m);
      cols[AblationMetricName(m)] = {{"book", OptJson(v[0])},
                                     {"laptop", OptJson(v[1])},
                                     {"others", OptJson(v[2])},
                                     {"mean", OptJson(v[3])}};
    }
    cj["paper_columns"] = cols;
    j["table3"].push_back(cj);
  }
  j["sweeps"] = OrderedJson::array();
  for (const auto& sw : r.sweeps) {
    OrderedJson s;
    s["term"] = sw.spec.term;
    s["what"] = sw.spec.what;
    s["levels"] = sw.spec.levels;
    s["series_kind"] = SweepSeriesName(sw.spec.series);
    s["series"] = sw.series;
    s["watch"] = AblationMetricName(sw.spec.watch);
    s["plot"] = "plots/" + SweepPlotName(sw);
    OrderedJson runs = OrderedJson::array();
    for (const auto& row : sw.runs) {
      OrderedJson rj = OrderedJson::array();
      for (const auto& c : row) rj.push_back(ConfigJson(c));
      runs.push_back(rj);
    }
    s["runs"] = runs;
    j["sweeps"].push_back(s);
  }
  j["sweeps_note"] = r.sweeps_note;
  return j;
}

namespace {

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

std::string CsvNum(const std::optional<double>& v) {
  if (!v) return "";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", *v);
  return buf;
}

// Protocol columns every CSV row carries: protocol, heads, head seed, data, frames.
struct CsvContext {
  std::string protocol, head_seed, data_line;
};

CsvContext ContextOf(const AblationResult& r) {
  CsvContext c;
  c.protocol = r.provenance.value("protocol", "");
  c.head_seed = std::to_string(r.provenance.at("base").value("seed", 0ULL));
  c.data_line = r.provenance.value("data_line", "");
  return c;
}

std::string CsvHeader(const std::vector<std::string>& lead) {
  std::vector<std::string> h = {"protocol", "heads", "overrides", "head_seed", "data"};
  for (const auto& x : lead) h.push_back(x);
  h.push_back("strategy");
  h.push_back("dims");
  h.push_back("category");
  for (AblationMetric m : kAllMetrics) h.emplace_back(AblationMetricName(m));
  for (const char* x : {"gt", "evaluated", "matched", "pose_failed"}) h.emplace_back(x);
  return Join(h, ",") + "\n";
}

void CsvRows(std::ostringstream& os, const CsvContext& ctx, const std::vector<std::string>& lead,
             const AblationConfigResult& c) {
  auto row = [&](const std::string& category, const AblationMetrics& m) {
    std::vector<std::string> f = {ctx.protocol, CsvField(c.heads), CsvField(c.overrides), ctx.head_seed,
                                  CsvField(ctx.data_line)};
    for (const auto& x : lead) f.push_back(CsvField(x));
    f.push_back(StrategyName(c.strategy));
    f.push_back(DimsSourceName(c.dims));
    f.push_back(category);
    for (AblationMetric k : kAllMetrics) f.push_back(CsvNum(m.Get(k)));
    f.push_back(std::to_string(m.gt));
    f.push_back(std::to_string(m.evaluated));
    f.push_back(std::to_string(m.matched));
    f.push_back(std::to_string(m.pose_failed));
    os << Join(f, ",") << "\n";
  };
  for (size_t i = 0; i < c.categories.size(); ++i) row(c.categories[i], c.per_category[i]);
  row("mean", c.mean);
}

}  // namespace

std::string Table2Csv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({});
  const CsvContext ctx = ContextOf(r);
  for (const auto& c : r.table2) CsvRows(os, ctx, {}, c);
  return os.str();
}

std::string Table3Csv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({});
  const CsvContext ctx = ContextOf(r);
  for (const auto& c : r.table3) {
    CsvRows(os, ctx, {}, c);
    // The paper's column groups as extra rows (metrics other than these two empty).
    const auto dims = Table3Columns(c, AblationMetric::kMeanRelDimsError);
    const auto ap = Table3Columns(c, AblationMetric::kApIou50);
    const char* names[4] = {"paper_column:book", "paper_column:laptop", "paper_column:others",
                            "paper_column:mean"};
    for (int k = 0; k < 4; ++k) {
      AblationMetrics m;
      m.values[static_cast<size_t>(AblationMetric::kApIou50)] = ap[k];
      m.values[static_cast<size_t>(AblationMetric::kMeanRelDimsError)] = dims[k];
      std::vector<std::string> f = {ctx.protocol,
                                    CsvField(c.heads),
                                    CsvField(c.overrides),
                                    ctx.head_seed,
                                    CsvField(ctx.data_line),
                                    StrategyName(c.strategy),
                                    DimsSourceName(c.dims),
                                    names[k]};
      for (AblationMetric x : kAllMetrics) f.push_back(CsvNum(m.Get(x)));
      for (int e = 0; e < 4; ++e) f.emplace_back("");
      os << Join(f, ",") << "\n";
    }
  }
  return os.str();
}

std::string SweepsCsv(const AblationResult& r) {
  std::ostringstream os;
  os << CsvHeader({"term", "level", "series"});
  const CsvContext ctx = ContextOf(r);
  for (const auto& sw : r.sweeps) {
    for (size_t l = 0; l < sw.runs.size(); ++l) {
      for (size_t s = 0; s < sw.series.size(); ++s) {
        CsvRows(os, ctx, {sw.spec.term, ShortNum(sw.spec.levels[l]), sw.series[s]}, sw.runs[l][s]);
      }
    }
  }
  return os.str();
}

namespace {

// OpenCV's Hershey fonts draw ASCII only: "°" would come out as "??".
std::string AsciiLabel(std::string s) {
  const std::string degree = "\u00b0";
  for (size_t at = s.find(degree); at != std::string::npos; at = s.find(degree))
    s.replace(at, degree.size(), " deg");
  return s;
}

// The legend entry of series `s` (RenderLinePlot's legend has room for about
// 16 characters): the series name, except for the base series, named by its
// strategy when its dims are predicted and "base" otherwise (the tables say
// which configuration that is).
std::string LegendName(const AblationSweep& sw, size_t s) {
  if (sw.spec.series != SweepSeries::kBase) return sw.series[s];
  const AblationConfigResult& r = sw.runs.front()[s];
  return r.dims == DimsSource::kPredicted ? StrategyName(r.strategy) : std::string("base");
}

}  // namespace

cv::Mat RenderSweepPlot(const AblationSweep& sw) {
  auto panel = [&](AblationMetric m) {
    LinePlot plot;
    // (The y label is left empty: RenderLinePlot draws it where a long one would overlap the title.)
    plot.title = AsciiLabel(AblationMetricLabel(m)) + " vs " + sw.spec.term + " (mean over categories)";
    plot.x_label = sw.spec.term;
    plot.y_label = "";
    const bool fraction = m == AblationMetric::kApIou50 || m == AblationMetric::kApAzimuth15 ||
                          m == AblationMetric::kApElevation10 || m == AblationMetric::kRecall ||
                          m == AblationMetric::kMeanIou;
    double y_max = 1.0;
    for (size_t s = 0; s < sw.series.size(); ++s) {
      PlotSeries series;
      series.name = LegendName(sw, s);
      for (size_t l = 0; l < sw.runs.size(); ++l) {
        const std::optional<double> v = sw.runs[l][s].mean.Get(m);
        series.x.push_back(sw.spec.levels[l]);
        series.y.push_back(v ? *v : std::nan(""));
        if (v) y_max = std::max(y_max, *v);
      }
      plot.series.push_back(std::move(series));
    }
    if (fraction) {
      plot.y_min = 0.0;
      plot.y_max = y_max > 1.0 ? std::ceil(y_max * 10.0) / 10.0 : 1.0;
    } else {
      // Errors: from 0 to a little above the largest value.
      double top = 0.0;
      for (const auto& series : plot.series) {
        for (double y : series.y) {
          if (std::isfinite(y)) top = std::max(top, y);
        }
      }
      plot.y_min = 0.0;
      plot.y_max = top > 0.0 ? 1.05 * top : 1.0;
    }
    return RenderLinePlot(plot, 620, 400);
  };
  cv::Mat left = panel(AblationMetric::kApIou50);
  const AblationMetric second =
      sw.spec.watch == AblationMetric::kApIou50 ? AblationMetric::kMeanError2d : sw.spec.watch;
  cv::Mat right = panel(second);
  cv::Mat out;
  cv::hconcat(left, right, out);
  return out;
}

// ---------------------------------------------------------------------------
// The job.

namespace {

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// A previous ablation folder (its marker says so) is replaced, with or without
// --force; a folder holding anything else is refused (PrepareOutputDir).
void PrepareAblateDir(const fs::path& out, bool force) {
  PrepareOutputDir(out, force || OutputMarkerKind(out) == "ablation", false, "ablation");
}

}  // namespace

std::vector<sim::SceneSpec> BuiltinSuiteScenes(const std::vector<std::string>& categories, int spp) {
  std::vector<sim::SceneSpec> scenes;
  for (const auto& c : categories) {
    scenes.push_back(sim::BuiltinScene(c));
    if (spp > 0) scenes.back().render.samples_per_pixel = spp;
  }
  return scenes;
}

void RenderBuiltinSuite(const std::vector<std::string>& categories, long long frames, std::uint64_t seed,
                        int spp, int threads, sim::ProgressMode progress, const fs::path& dir,
                        std::ostream& log, bool images) {
  const std::vector<sim::SceneSpec> scenes = BuiltinSuiteScenes(categories, spp);
  for (size_t i = 0; i < scenes.size(); ++i) {
    sim::RenderJobOptions r;
    r.images = images;
    r.out = dir / categories[i];
    r.frames = frames;
    r.seed = seed;
    r.threads = threads;
    r.progress = progress;
    r.log = &log;
    r.label = "render " + categories[i];
    sim::RenderDataset(scenes[i], r);
  }
  WriteSuiteIndex(dir, categories);
}

namespace {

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

void WriteAblationHtml(const fs::path& file, const AblationResult& r,
                       const std::vector<DatasetIndex>& datasets,
                       const std::map<std::string, std::string>& plots) {
  HtmlPage page;
  page.title = "cpsim ablation report";
  page.summary =
      "The decoding-strategy grid (paper Table II), the dims-source grid (Table III) and sweeps of every "
      "synthetic-network error term, on rendered frames with exact ground truth.";
  page.provenance.emplace_back("cpsim", kCpsimVersion);
  page.provenance.emplace_back("protocol and data", r.protocol_line);
  page.provenance.emplace_back("data", r.provenance.value("data", ""));
  page.provenance.emplace_back("base heads", r.base.heads);
  page.provenance.emplace_back("configurations", std::to_string(r.configurations) + " evaluated from " +
                                                     std::to_string(r.heads_variants) + " heads variants");
  page.provenance.emplace_back("files",
                               "ablation.md, ablation.json, table2.csv, table3.csv, sweeps.csv, plots/, "
                               "report/ (base configuration: report.md, report.json, report.csv)");
  HtmlSection base = EvalReportSection(r.base.report, r.protocol_line);
  base.title = "Table I layout of the base configuration";
  page.sections.push_back(std::move(base));
  HtmlSection grids;
  grids.id = "ablation";
  grids.title = "Ablation tables";
  for (const TableText& t : AblationTables(r)) {
    HtmlTable h;
    h.id = t.id;
    h.caption = t.caption;
    h.header = t.header;
    h.rows = t.rows;
    h.note = t.note;
    grids.tables.push_back(std::move(h));
  }
  if (!r.sweeps_note.empty()) grids.paragraphs.push_back(r.sweeps_note);
  page.sections.push_back(std::move(grids));
  if (!r.sweeps.empty()) {
    HtmlSection s;
    s.id = "sweep-plots";
    s.title = "Sweep plots";
    s.paragraphs.push_back(r.protocol_line +
                           ". Left: AP@0.5 3D IoU; right: the metric the term should move most.");
    for (const auto& sw : r.sweeps) {
      HtmlImage im;
      im.id = "plot-" + sw.spec.term;
      im.caption = sw.spec.term + ": " + sw.spec.what;
      im.bytes = plots.at(sw.spec.term);
      s.images.push_back(std::move(im));
    }
    page.sections.push_back(std::move(s));
  }
  page.sections.push_back(OverlaySection(r.base_records, datasets, r.base_predictions));
  WriteFileAtomic(file, RenderHtmlPage(page));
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

// ---------------------------------------------------------------------------
// Regression against a golden file.

namespace {

constexpr char kGoldenFormat[] = "cpsim-regression-golden";
constexpr int kGoldenVersion = 1;
const std::vector<std::string> kCountKeys = {"evaluated", "matched"};

std::vector<std::string> GoldenValueKeys() {
  std::vector<std::string> keys;
  for (AblationMetric m : kAllMetrics) keys.emplace_back(AblationMetricName(m));
  for (const auto& k : kCountKeys) keys.push_back(k);
  return keys;
}

OrderedJson MetricsToGoldenJson(const AblationMetrics& m) {
  OrderedJson j;
  for (AblationMetric k : kAllMetrics) j[AblationMetricName(k)] = OptJson(m.Get(k));
  j["evaluated"] = m.evaluated;
  j["matched"] = m.matched;
  return j;
}

OrderedJson ConfigMetricsJson(const AblationConfigResult& r) {
  OrderedJson j;
  for (size_t i = 0; i < r.categories.size(); ++i)
    j[r.categories[i]] = MetricsToGoldenJson(r.per_category[i]);
  j["mean"] = MetricsToGoldenJson(r.mean);
  return j;
}

std::string GoldenNum(const OrderedJson& v) {
  if (v.is_null()) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.6g", v.get<double>());
  return buf;
}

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

double GoldenFile::Tolerance(const std::string& metric) const {
  for (const auto& [k, v] : tolerances) {
    if (k == metric) return v;
  }
  CPSIM_CHECK(false, "no tolerance for " + metric);
  return 0.0;
}

std::vector<std::pair<std::string, double>> DefaultGoldenTolerances() {
  return {{"ap_iou_50", 1e-3},       {"mean_error_2d", 1e-4}, {"ap_azimuth_15", 1e-3},
          {"ap_elevation_10", 1e-3}, {"mean_iou", 1e-3},      {"mean_rel_dims_error", 1e-3},
          {"recall", 1e-3},          {"evaluated", 0.0},      {"matched", 0.0}};
}

GoldenFile ReadGoldenFile(const fs::path& file) {
  const Json j = ReadJsonFile(file);
  // The metrics are kept in the file's key order (a rewrite changes only values).
  const OrderedJson ordered = OrderedJson::parse(ReadFileBytes(file));
  const JsonPath at(file.string());
  if (!j.is_object()) at.Fail("a JSON object (a cpsim golden file)");
  CheckKeys(j, {"format", "version", "description", "suite", "protocol", "tolerances", "configs"}, at);
  if (GetString(Member(j, "format", at), at / "format") != kGoldenFormat) {
    (at / "format").Fail(std::string("\"") + kGoldenFormat + "\"");
  }
  if (GetInt(Member(j, "version", at), at / "version", 1, 1000) != kGoldenVersion) {
    (at / "version").Fail("version " + std::to_string(kGoldenVersion));
  }
  GoldenFile g;
  g.description = GetString(Member(j, "description", at), at / "description");
  const Json& suite = Member(j, "suite", at);
  const JsonPath sat = at / "suite";
  if (!suite.is_object()) sat.Fail("an object");
  if (HasMember(suite, "data")) {
    CheckKeys(suite, {"data"}, sat);
    g.data = GetString(Member(suite, "data", sat), sat / "data");
    if (g.data.empty()) (sat / "data").Fail("a dataset or suite folder");
  } else {
    CheckKeys(suite, {"categories", "frames", "seed", "samples_per_pixel"}, sat);
    const Json& cats = Member(suite, "categories", sat);
    if (!cats.is_array() || cats.empty())
      (sat / "categories").Fail("a non-empty list of built-in scene names");
    for (size_t i = 0; i < cats.size(); ++i)
      g.categories.push_back(GetString(cats[i], (sat / "categories")[i]));
    g.frames = GetInt(Member(suite, "frames", sat), sat / "frames", 1, 100000);
    g.seed = static_cast<std::uint64_t>(GetInt(Member(suite, "seed", sat), sat / "seed", 0, (1LL << 62)));
    g.samples_per_pixel =
        static_cast<int>(GetInt(Member(suite, "samples_per_pixel", sat), sat / "samples_per_pixel", 0, 4096));
  }
  g.protocol =
      ParseProtocol(GetString(Member(j, "protocol", at), at / "protocol"), file.string(), "key 'protocol'");
  const Json& tol = Member(j, "tolerances", at);
  const JsonPath tat = at / "tolerances";
  if (!tol.is_object()) tat.Fail("an object {metric: tolerance}");
  const std::vector<std::string> keys = GoldenValueKeys();
  CheckKeys(tol, keys, tat);
  for (const auto& k : keys) g.tolerances.emplace_back(k, GetNumber(Member(tol, k, tat), tat / k, 0.0, 1e9));
  const Json& configs = Member(j, "configs", at);
  if (!configs.is_array() || configs.empty()) (at / "configs").Fail("a non-empty list of configurations");
  std::set<std::string> names;
  for (size_t i = 0; i < configs.size(); ++i) {
    const Json& c = configs[i];
    const JsonPath cat = (at / "configs")[i];
    if (!c.is_object()) cat.Fail("an object");
    CheckKeys(c,
              {"name", "heads", "synthetic", "head_seed", "strategy", "dims", "scale", "input_size", "resize",
               "metrics"},
              cat);
    GoldenConfig gc;
    gc.name = GetString(Member(c, "name", cat), cat / "name");
    if (gc.name.empty() || !names.insert(gc.name).second) (cat / "name").Fail("a unique, non-empty name");
    InferOptions& io = gc.infer;
    const std::string src = file.string();
    io.heads = ParseHeadSourceSpec(GetString(Member(c, "heads", cat), cat / "heads"), src);
    io.head_options.synthetic_overrides = GetString(Member(c, "synthetic", cat), cat / "synthetic");
    io.head_options.seed =
        static_cast<std::uint64_t>(GetInt(Member(c, "head_seed", cat), cat / "head_seed", 0, (1LL << 62)));
    io.decode.strategy = ParseStrategy(GetString(Member(c, "strategy", cat), cat / "strategy"), src);
    io.pose.dims_source = ParseDimsSource(GetString(Member(c, "dims", cat), cat / "dims"), src,
                                          "key 'configs[" + std::to_string(i) + "].dims'");
    io.scale = ParseScaleMethod(GetString(Member(c, "scale", cat), cat / "scale"), src);
    const std::vector<double> size = GetNumbers(Member(c, "input_size", cat), cat / "input_size", 2);
    io.head_options.input_width = static_cast<int>(size[0]);
    io.head_options.input_height = static_cast<int>(size[1]);
    io.head_options.resize = ParseResizeMode(GetString(Member(c, "resize", cat), cat / "resize"), src,
                                             "key 'configs[" + std::to_string(i) + "].resize'");
    if (io.scale == ScaleMethod::kHeight)
      (cat / "scale").Fail("plane, depth, gt or none (height needs a known height)");
    try {
      io.Check();
      if (io.heads.kind == HeadSourceSpec::Kind::kSynthetic) HeadsKey(io);  // validates the overrides
    } catch (const InputError& e) {
      cat.Fail(std::string("a valid configuration (") + e.what() + ")");
    }
    if (HasMember(c, "metrics") && !Member(c, "metrics", cat).is_null()) {
      const Json& m = Member(c, "metrics", cat);
      if (!m.is_object() || !m.contains("mean"))
        (cat / "metrics").Fail("an object {category: {metric: value}, \"mean\": ...}");
      for (auto it = m.begin(); it != m.end(); ++it) {
        const JsonPath mat = cat / "metrics" / it.key();
        if (!it.value().is_object()) mat.Fail("an object {metric: value or null}");
        CheckKeys(it.value(), keys, mat);
        for (const auto& k : keys) {
          const Json& v = Member(it.value(), k, mat);
          if (!v.is_null()) GetNumber(v, mat / k);
        }
      }
      gc.metrics = ordered.at("configs").at(i).at("metrics");
    }
    g.configs.push_back(std::move(gc));
  }
  return g;
}

OrderedJson GoldenToJson(const GoldenFile& g) {
  OrderedJson j;
  j["format"] = kGoldenFormat;
  j["version"] = kGoldenVersion;
  j["description"] = g.description;
  OrderedJson suite;
  if (!g.data.empty()) {
    suite["data"] = g.data;
  } else {
    suite["categories"] = g.categories;
    suite["frames"] = g.frames;
    suite["seed"] = g.seed;
    suite["samples_per_pixel"] = g.samples_per_pixel;
  }
  j["suite"] = suite;
  j["protocol"] = ProtocolName(g.protocol);
  OrderedJson tol;
  for (const auto& [k, v] : g.tolerances) tol[k] = v;
  j["tolerances"] = tol;
  OrderedJson configs = OrderedJson::array();
  for (const auto& c : g.configs) {
    OrderedJson cj;
    cj["name"] = c.name;
    cj["heads"] = c.infer.heads.ToString();
    cj["synthetic"] = c.infer.head_options.synthetic_overrides;
    cj["head_seed"] = c.infer.head_options.seed;
    cj["strategy"] = StrategyName(c.infer.decode.strategy);
    cj["dims"] = DimsSourceName(c.infer.pose.dims_source);
    cj["scale"] = ScaleMethodName(c.infer.scale);
    cj["input_size"] = {c.infer.head_options.input_width, c.infer.head_options.input_height};
    cj["resize"] = ResizeModeName(c.infer.head_options.resize);
    cj["metrics"] = c.metrics.is_null() ? OrderedJson(nullptr) : c.metrics;
    configs.push_back(cj);
  }
  j["configs"] = configs;
  return j;
}

void RegressOptions::Check() const {
  if (golden.empty()) throw InputError("--golden", "", "a golden file");
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
}

GoldenFile MeasureGolden(const GoldenFile& golden, const RegressOptions& o, std::ostream& log) {
  o.Check();
  fs::path work = o.work;
  bool remove_work = false;
  std::vector<DatasetIndex> datasets;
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
  datasets = OpenDatasets(data);
  GoldenFile out = golden;
  for (GoldenConfig& c : out.configs) {
    AblateOptions a;
    a.infer = c.infer;
    a.eval = EvalOptions::ForProtocol(golden.protocol);
    a.table2 = false;
    a.table3 = false;
    a.sweeps = true;
    a.sweep_specs.clear();  // the base configuration only
    a.threads = o.threads;
    std::ostringstream quiet;
    const AblationResult r = RunAblation(datasets, a, quiet);
    log << "cpsim regress: " << c.name << " (" << c.infer.heads.ToString() << ", "
        << StrategyName(c.infer.decode.strategy) << ", " << DimsSourceName(c.infer.pose.dims_source)
        << "): AP@0.5 " << Fixed(r.base.mean.Get(AblationMetric::kApIou50)) << "\n";
    c.metrics = ConfigMetricsJson(r.base);
  }
  return out;
}

RegressionResult CompareGolden(const GoldenFile& golden, const GoldenFile& measured) {
  RegressionResult result;
  result.measured = measured;
  const std::vector<std::string> keys = GoldenValueKeys();
  std::map<std::string, const GoldenConfig*> got_configs;
  for (const auto& c : measured.configs) got_configs[c.name] = &c;
  for (const GoldenConfig& g : golden.configs) {
    const auto found = got_configs.find(g.name);
    const OrderedJson empty = OrderedJson::object();
    const OrderedJson& want = g.metrics.is_null() ? empty : g.metrics;
    const OrderedJson& got =
        found == got_configs.end() || found->second->metrics.is_null() ? empty : found->second->metrics;
    std::set<std::string> categories;
    for (auto it = want.begin(); it != want.end(); ++it) categories.insert(it.key());
    for (auto it = got.begin(); it != got.end(); ++it) categories.insert(it.key());
    for (const auto& cat : categories) {
      const bool in_golden = want.contains(cat), in_got = got.contains(cat);
      for (const auto& k : keys) {
        const double tol = golden.Tolerance(k);
        ++result.compared;
        RegressionMismatch m{g.name,
                             k,
                             cat,
                             in_golden ? GoldenNum(want[cat][k]) : "missing",
                             in_got ? GoldenNum(got[cat][k]) : "missing",
                             tol};
        if (!in_golden || !in_got) {
          result.mismatches.push_back(m);
          continue;
        }
        const OrderedJson& a = want[cat][k];
        const OrderedJson& b = got[cat][k];
        bool ok = false;
        if (a.is_null() || b.is_null()) {
          ok = a.is_null() && b.is_null();
        } else {
          ok = std::abs(a.get<double>() - b.get<double>()) <= tol;
        }
        if (!ok) result.mismatches.push_back(m);
      }
    }
  }
  for (const auto& c : measured.configs) {
    bool known = false;
    for (const auto& g : golden.configs) known = known || g.name == c.name;
    if (!known) result.mismatches.push_back({c.name, "(config)", "", "missing", "present", 0.0});
  }
  return result;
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

std::string RegressionResult::DiffTable() const {
  std::ostringstream os;
  os << "| config | metric | category | golden | got | tolerance |\n|---|---|---|---|---|---|\n";
  for (const auto& m : mismatches) {
    os << "| " << m.config << " | " << m.metric << " | " << m.category << " | " << m.golden << " | " << m.got
       << " | " << ShortNum(m.tolerance) << " |\n";
  }
  return os.str();
}

}  // namespace cpsim::cli
