#include "pipeline/experiment/ablation.h"

#include <map>
#include <memory>
#include <ostream>
#include <set>
#include <utility>

#include "pipeline/core/error.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/text.h"
#include "pipeline/core/version.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {

const std::vector<DimsSource> kTable3Dims = {DimsSource::kLifting, DimsSource::kPredicted,
                                             DimsSource::kGroundTruth};

InferOptions DefaultAblationInfer() {
  InferOptions o;
  o.heads = ParseHeadSourceSpec("synthetic:typical");
  return o;
}
void AblationOptions::Check() const {
  if (frames < 0 || frames > 100000) throw InputError("--frames", "", "frames per category in [1, 100000]");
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
    if (!IsSweepableKey(s.term)) {
      throw InputError("--sweep", "'" + s.term + "'",
                       "a sweepable synthetic-network parameter (" + SweepableKeys() + ")");
    }
    if (!terms.insert(s.term).second) throw InputError("--sweep", "'" + s.term + "'", "each term once");
    if (s.levels.size() < 2) throw InputError("--sweep", "'" + s.term + "'", "at least 2 levels");
    for (double level : s.levels) {  // each level within the key's range
      SyntheticNetworkOptions check;
      ApplySyntheticOverrides(s.term + "=" + FormatShortest(level), &check, "--sweep " + s.term);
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
         FormatShortest(h.oracle.min_overlap) + "|" + std::to_string(h.oracle.fill_radius) + "|" +
         std::to_string(h.oracle.num_classes) + "|" +
         (io.heads.kind == HeadSourceSpec::Kind::kOracle ? "" : h.synthetic_overrides);
}

class Planner {
 public:
  explicit Planner(const AblationOptions& o) : o_(o) {}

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
  const AblationOptions& o_;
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
namespace {

// The frames of `datasets` in dataset and frame order, at most `max_per_dataset`
// of each (0 = all).
std::vector<FrameRef> SelectFrames(const std::vector<DatasetIndex>& datasets, long long max_per_dataset) {
  std::vector<FrameRef> frames;
  for (const auto& ds : datasets) {
    long long taken = 0;
    for (long long i : ds.frames) {
      if (max_per_dataset > 0 && taken >= max_per_dataset) break;
      FrameRef f;
      f.dataset = &ds;
      f.frame_index = i;
      f.single = ds;
      f.single.frames = {i};
      frames.push_back(std::move(f));
      ++taken;
    }
  }
  return frames;
}

struct SweepPlan {
  SweepSpec spec;
  std::vector<std::string> series;
  std::vector<std::vector<size_t>> slots;  // [level][series]
};

// The (strategy, dims) curves of a sweep and their names.
std::vector<std::pair<Strategy, DimsSource>> SweepCurves(const AblationOptions& o, const SweepSpec& spec,
                                                         std::vector<std::string>* names) {
  const Strategy base_s = o.infer.decode.strategy;
  const DimsSource base_d = o.infer.pose.dims_source;
  std::vector<std::pair<Strategy, DimsSource>> series;
  switch (spec.series) {
    case SweepSeries::kStrategies:
      for (Strategy s : o.strategies) {
        series.emplace_back(s, base_d);
        names->push_back(StrategyName(s));
      }
      break;
    case SweepSeries::kDims:
      for (DimsSource d : kTable3Dims) {
        series.emplace_back(base_s, d);
        names->push_back(DimsSourceName(d));
      }
      break;
    case SweepSeries::kBase:
      series.emplace_back(base_s, base_d);
      names->push_back(StrategyName(base_s) + "/" + DimsSourceName(base_d));
      break;
  }
  return series;
}

// The sweeps' slots. Sweeps over "oracle" heads use synthetic:oracle, which is
// the oracle encoder bit for bit: `planned` (the options `plan` reads) is
// switched to it. Heads that are neither leave a note instead.
std::vector<SweepPlan> PlanSweeps(const AblationOptions& o, AblationOptions* planned, Planner* plan,
                                  std::string* note) {
  std::vector<SweepPlan> plans;
  if (!o.sweeps || o.sweep_specs.empty()) return plans;
  const bool synthetic = o.infer.heads.kind == HeadSourceSpec::Kind::kSynthetic;
  const bool oracle = o.infer.heads.kind == HeadSourceSpec::Kind::kOracle;
  if (!synthetic && !oracle) {
    *note = "Sweeps need synthetic (or oracle) heads; the heads are " + o.infer.heads.ToString() +
            ", so no sweep was run.";
    return plans;
  }
  if (oracle) {
    planned->infer.heads = ParseHeadSourceSpec("synthetic:oracle");
    planned->infer.head_options.synthetic_overrides = "";
  }
  for (const SweepSpec& spec : o.sweep_specs) {
    SweepPlan sp;
    sp.spec = spec;
    const std::vector<std::pair<Strategy, DimsSource>> series = SweepCurves(o, spec, &sp.series);
    for (double level : spec.levels) {
      const std::string ov = spec.term + "=" + FormatShortest(level);
      // Validate the level now (range of the key).
      SyntheticNetworkOptions check;
      ApplySyntheticOverrides(ov, &check, "--sweep " + spec.term);
      std::vector<size_t> row;
      for (const auto& [s, d] : series) row.push_back(plan->Slot(ov, " + " + ov, s, d));
      sp.slots.push_back(std::move(row));
    }
    plans.push_back(std::move(sp));
  }
  return plans;
}

// Runs one heads variant: its heads once per frame, decoded by every slot of
// the variant, then each slot evaluated. The base slot's records and
// predictions go into `result`.
void RunVariant(const HeadsVariant& hv, const std::vector<FrameRef>& frames,
                const std::vector<FrameAnnotation>& gts, const AblationOptions& o, size_t base_slot,
                std::vector<ConfigSlot>* slots, AblationResult* result) {
  const std::unique_ptr<HeadSource> source = MakeHeadSource(hv.infer.heads, hv.infer.head_options);
  std::vector<std::vector<FramePrediction>> preds(hv.slots.size(),
                                                  std::vector<FramePrediction>(frames.size()));
  std::vector<InferOptions> slot_options;
  for (size_t k = 0; k < hv.slots.size(); ++k) {
    InferOptions io = hv.infer;
    io.decode.strategy = (*slots)[hv.slots[k]].strategy;
    io.pose.dims_source = (*slots)[hv.slots[k]].dims;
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
    ConfigSlot& cs = (*slots)[hv.slots[static_cast<size_t>(k)]];
    const bool is_base = hv.slots[static_cast<size_t>(k)] == base_slot;
    AblationConfigResult r =
        EvaluateConfig(gts, preds[static_cast<size_t>(k)], o.eval, is_base ? &result->base_records : nullptr);
    r.heads = cs.result.heads;
    r.overrides = cs.result.overrides;
    r.strategy = cs.strategy;
    r.dims = cs.dims;
    cs.result = std::move(r);
    cs.done = true;
  });
  for (size_t k = 0; k < hv.slots.size(); ++k) {
    if (hv.slots[k] == base_slot) result->base_predictions = std::move(preds[k]);
  }
}

// The tables' line and the JSON provenance of `result`.
void FillProvenance(const std::vector<DatasetIndex>& datasets, const std::vector<FrameRef>& frames,
                    const AblationOptions& o, AblationResult* result) {
  const std::string data_line = DataLine(datasets, frames);
  result->protocol_line = ProtocolLine(o.eval, o.infer, data_line, /*with_pipeline=*/false);
  OrderedJson& p = result->provenance;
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
  p["heads_variants"] = result->heads_variants;
  p["configurations"] = result->configurations;
}

}  // namespace

AblationResult RunAblation(const std::vector<DatasetIndex>& datasets, const AblationOptions& o,
                           std::ostream& log) {
  o.Check();
  if (datasets.empty())
    throw InputError(o.data.empty() ? "--data" : o.data.string(), "", "at least one dataset");
  const std::vector<FrameRef> frames = SelectFrames(datasets, o.frames);
  if (frames.empty()) throw InputError(datasets.front().root.string(), "", "a dataset with frames");
  std::vector<FrameAnnotation> gts(frames.size());
  ParallelFor(static_cast<long long>(frames.size()), o.threads, [&](long long n) {
    gts[static_cast<size_t>(n)] =
        frames[static_cast<size_t>(n)].dataset->ReadFrame(frames[static_cast<size_t>(n)].frame_index);
  });

  // Plan: every configuration the grids need, deduplicated.
  AblationOptions planned = o;
  Planner plan(planned);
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
  const std::vector<SweepPlan> sweep_plans = PlanSweeps(o, &planned, &plan, &result.sweeps_note);

  // Execute: heads once per variant and frame; every slot of the variant decodes them.
  const std::vector<HeadsVariant>& variants = plan.variants();
  std::vector<ConfigSlot>& slots = plan.slots();
  for (size_t v = 0; v < variants.size(); ++v) {
    const HeadsVariant& hv = variants[v];
    log << "cpsim ablate: [" << (v + 1) << "/" << variants.size() << "] heads " << hv.label << ": "
        << hv.slots.size() << " configuration" << (hv.slots.size() == 1 ? "" : "s") << "\n";
    RunVariant(hv, frames, gts, o, base_slot, &slots, &result);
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
  FillProvenance(datasets, frames, o, &result);
  return result;
}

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
  out[2] = MeanOfDefined(others);
  out[3] = MeanOfDefined(all);
  return out;
}

}  // namespace cpsim
