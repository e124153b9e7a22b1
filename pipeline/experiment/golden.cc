#include "pipeline/experiment/golden.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <ostream>
#include <set>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/text.h"
#include "pipeline/experiment/ablation.h"

namespace fs = std::filesystem;

namespace cpsim {

namespace {

constexpr char kGoldenFormat[] = "cpsim-regression-golden";
constexpr int kGoldenVersion = 1;
const std::vector<std::string> kCountKeys = {"evaluated", "matched"};

std::vector<std::string> GoldenValueKeys() {
  std::vector<std::string> keys;
  for (AblationMetric m : kAllAblationMetrics) keys.emplace_back(AblationMetricName(m));
  for (const auto& k : kCountKeys) keys.push_back(k);
  return keys;
}

OrderedJson MetricsToGoldenJson(const AblationMetrics& m) {
  OrderedJson j;
  for (AblationMetric k : kAllAblationMetrics) j[AblationMetricName(k)] = ToJson(m.Get(k));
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
namespace {

// "suite": {"data": DIR} or the built-in suite's categories, frames, seed, spp.
void ReadGoldenSuite(const Json& suite, const JsonPath& sat, GoldenFile* g) {
  if (!suite.is_object()) sat.Fail("an object");
  if (HasMember(suite, "data")) {
    CheckKeys(suite, {"data"}, sat);
    g->data = GetString(Member(suite, "data", sat), sat / "data");
    if (g->data.empty()) (sat / "data").Fail("a dataset or suite folder");
    return;
  }
  CheckKeys(suite, {"categories", "frames", "seed", "samples_per_pixel"}, sat);
  const Json& cats = Member(suite, "categories", sat);
  if (!cats.is_array() || cats.empty()) (sat / "categories").Fail("a non-empty list of built-in scene names");
  for (size_t i = 0; i < cats.size(); ++i)
    g->categories.push_back(GetString(cats[i], (sat / "categories")[i]));
  g->frames = GetInt(Member(suite, "frames", sat), sat / "frames", 1, 100000);
  g->seed = static_cast<std::uint64_t>(GetInt(Member(suite, "seed", sat), sat / "seed", 0, (1LL << 62)));
  g->samples_per_pixel =
      static_cast<int>(GetInt(Member(suite, "samples_per_pixel", sat), sat / "samples_per_pixel", 0, 4096));
}

// A configuration's heads, strategy, dims, scale, input size and resize mode.
InferOptions ReadGoldenInfer(const Json& c, const JsonPath& cat, size_t i, const std::string& src) {
  InferOptions io;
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
    if (io.heads.kind == HeadSourceSpec::Kind::kSynthetic) {
      SyntheticOptionsFor(io.heads, io.head_options);  // validates the preset and the overrides
    }
  } catch (const InputError& e) {
    cat.Fail(std::string("a valid configuration (") + e.what() + ")");
  }
  return io;
}

// "metrics": {category: {metric: value or null}, "mean": ...}: checked; the
// caller keeps the file's own (ordered) copy.
void CheckGoldenMetrics(const Json& m, const JsonPath& cat, const std::vector<std::string>& keys) {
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
}

}  // namespace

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
  ReadGoldenSuite(Member(j, "suite", at), at / "suite", &g);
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
    gc.infer = ReadGoldenInfer(c, cat, i, file.string());
    if (HasMember(c, "metrics") && !Member(c, "metrics", cat).is_null()) {
      CheckGoldenMetrics(Member(c, "metrics", cat), cat, keys);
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

GoldenFile MeasureGoldenConfigs(const GoldenFile& golden, const std::vector<DatasetIndex>& datasets,
                                int threads, std::ostream& log) {
  GoldenFile out = golden;
  for (GoldenConfig& c : out.configs) {
    AblationOptions a;
    a.infer = c.infer;
    a.eval = EvalOptions::ForProtocol(golden.protocol);
    a.table2 = false;
    a.table3 = false;
    a.sweeps = true;
    a.sweep_specs.clear();  // the base configuration only
    a.threads = threads;
    std::ostringstream quiet;
    const AblationResult r = RunAblation(datasets, a, quiet);
    log << "cpsim regress: " << c.name << " (" << c.infer.heads.ToString() << ", "
        << StrategyName(c.infer.decode.strategy) << ", " << DimsSourceName(c.infer.pose.dims_source)
        << "): AP@0.5 " << FormatFixed(r.base.mean.Get(AblationMetric::kApIou50), 4) << "\n";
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

std::string RegressionResult::DiffTable() const {
  std::ostringstream os;
  os << "| config | metric | category | golden | got | tolerance |\n|---|---|---|---|---|---|\n";
  for (const auto& m : mismatches) {
    os << "| " << m.config << " | " << m.metric << " | " << m.category << " | " << m.golden << " | " << m.got
       << " | " << FormatShortest(m.tolerance) << " |\n";
  }
  return os.str();
}

}  // namespace cpsim
