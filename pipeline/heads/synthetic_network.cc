#include "pipeline/heads/synthetic_network.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/random.h"
#include "pipeline/core/text.h"

namespace cpsim {
namespace {

using Opt = SyntheticNetworkOptions;

// One numeric parameter: name (= field name), range, preset values
// {oracle, clean, typical, hard}.
struct Param {
  const char* name;
  double Opt::*field;
  double lo;
  double hi;
  double preset[4];
};

// clang-format off
const Param kParams[] = {
    {"miss_base",             &Opt::miss_base,             0, 1,  {0, 0.01, 0.03, 0.08}},
    {"miss_occluded",         &Opt::miss_occluded,         0, 1,  {0, 0.2, 0.5, 0.8}},
    {"miss_truncated",        &Opt::miss_truncated,        0, 1,  {0, 0.1, 0.3, 0.5}},
    {"miss_small",            &Opt::miss_small,            0, 1,  {0, 0.1, 0.3, 0.5}},
    {"small_size",            &Opt::small_size,            1e-6, 1e6, {8, 8, 8, 8}},
    {"score_mean",            &Opt::score_mean,            0, 1,  {1, 0.9, 0.75, 0.6}},
    {"score_occluded",        &Opt::score_occluded,        0, 1,  {0, 0.2, 0.3, 0.4}},
    {"score_sigma",           &Opt::score_sigma,           0, 1,  {0, 0.03, 0.08, 0.12}},
    {"score_min",             &Opt::score_min,             0, 1,  {0.02, 0.02, 0.02, 0.02}},
    {"center_sigma",          &Opt::center_sigma,          0, 16, {0, 0.15, 0.4, 0.8}},
    {"wh_sigma",              &Opt::wh_sigma,              0, 2,  {0, 0.03, 0.08, 0.15}},
    {"disp_sigma",            &Opt::disp_sigma,            0, 1,  {0, 0.01, 0.03, 0.06}},
    {"vertex_sigma",          &Opt::vertex_sigma,          0, 16, {0, 0.2, 0.5, 1.0}},
    {"vertex_score_mean",     &Opt::vertex_score_mean,     0, 1,  {1, 0.85, 0.7, 0.6}},
    {"vertex_score_sigma",    &Opt::vertex_score_sigma,    0, 1,  {0, 0.05, 0.1, 0.15}},
    {"missing_base",          &Opt::missing_base,          0, 1,  {0, 0.01, 0.03, 0.08}},
    {"missing_occluded",      &Opt::missing_occluded,      0, 1,  {0, 0.2, 0.5, 0.7}},
    {"missing_self_occluded", &Opt::missing_self_occluded, 0, 1,  {0, 0.1, 0.3, 0.5}},
    {"missing_unsupported",   &Opt::missing_unsupported,   0, 1,  {0, 0.1, 0.3, 0.5}},
    {"outside_peak",          &Opt::outside_peak,          0, 1,  {0, 0, 0.1, 0.2}},
    {"weak_factor",           &Opt::weak_factor,           0, 1,  {1, 0.8, 0.6, 0.5}},
    {"dims_sigma",            &Opt::dims_sigma,            0, 2,  {0, 0.03, 0.08, 0.15}},
    {"dims_thin_power",       &Opt::dims_thin_power,       0, 4,  {0.5, 0.5, 0.5, 0.5}},
    {"yaw_flip",              &Opt::yaw_flip,              0, 1,  {0, 0.02, 0.1, 0.25}},
    {"yaw_flip_tolerance",    &Opt::yaw_flip_tolerance,    0, 1,  {0.15, 0.15, 0.15, 0.15}},
    {"yaw_flip_heatmap",      &Opt::yaw_flip_heatmap,      0, 1,  {0.5, 0.5, 0.5, 0.5}},
    {"fp_rate",               &Opt::fp_rate,               0, 20, {0, 0.05, 0.3, 1.0}},
    {"fp_near_object",        &Opt::fp_near_object,        0, 1,  {0.5, 0.5, 0.5, 0.5}},
    {"fp_score_min",          &Opt::fp_score_min,          0, 1,  {0.2, 0.2, 0.2, 0.2}},
    {"fp_score_max",          &Opt::fp_score_max,          0, 1,  {0.6, 0.6, 0.7, 0.8}},
    {"heatmap_noise",         &Opt::heatmap_noise,         0, 1,  {0, 0.02, 0.05, 0.1}},
};
// clang-format on

const std::vector<std::string> kPresetNames = {"oracle", "clean", "typical", "hard"};

// Messages print the parameters' bounds with 17 significant digits (every double).
std::string Num(double v) { return FormatNumber(v, 17); }

[[noreturn]] void Bad(const std::string& source, const std::string& key, const std::string& what) {
  throw InputError(source, "key '" + key + "'", "expected " + what);
}

double ParseDouble(const std::string& v, const std::string& source, const std::string& key) {
  if (v.empty()) Bad(source, key, "a number, got an empty value");
  errno = 0;
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (end != v.c_str() + v.size() || errno == ERANGE || !std::isfinite(d)) {
    Bad(source, key, "a finite number, got '" + v + "'");
  }
  return d;
}

long long ParseInteger(const std::string& v, const std::string& source, const std::string& key, long long lo,
                       long long hi) {
  errno = 0;
  char* end = nullptr;
  const long long x = v.empty() ? 0 : std::strtoll(v.c_str(), &end, 10);
  if (v.empty() || end != v.c_str() + v.size() || errno == ERANGE || x < lo || x > hi) {
    Bad(source, key,
        "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'");
  }
  return x;
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// Poisson draw (Knuth's multiplication method; lambda <= 20 keeps it exact enough).
int Poisson(Rng& rng, double lambda) {
  if (lambda <= 0.0) return 0;
  const double limit = std::exp(-lambda);
  int k = 0;
  double p = rng.Uniform();
  while (p > limit && k < 1000) {
    ++k;
    p *= rng.Uniform();
  }
  return k;
}

}  // namespace

void SyntheticNetworkOptions::Check() const {
  const std::string src = "synthetic network options";
  for (const Param& p : kParams) {
    const double v = this->*p.field;
    if (!(std::isfinite(v) && v >= p.lo && v <= p.hi)) {
      Bad(src, p.name, "a value in [" + Num(p.lo) + ", " + Num(p.hi) + "], got " + Num(v));
    }
  }
  if (fp_score_max < fp_score_min)
    Bad(src, "fp_score_max", "a value >= fp_score_min (" + Num(fp_score_min) + ")");
  try {
    oracle.Check();
  } catch (const InputError& e) {
    throw InputError(src, e.location(), e.expectation());
  }
}

std::string SyntheticNetworkOptions::ToOverrideString() const {
  std::string s = "seed=" + std::to_string(seed);
  for (const Param& p : kParams) s += std::string(",") + p.name + "=" + Num(this->*p.field);
  s += std::string(",reference_truncation=") + (oracle.reference_truncation ? "true" : "false");
  s += ",min_overlap=" + Num(oracle.min_overlap);
  s += ",fill_radius=" + std::to_string(oracle.fill_radius);
  s += ",num_classes=" + std::to_string(oracle.num_classes);
  return s;
}

OrderedJson SyntheticNetworkOptions::ToJson() const {
  OrderedJson j;
  j["seed"] = seed;
  for (const Param& p : kParams) j[p.name] = this->*p.field;
  j["reference_truncation"] = oracle.reference_truncation;
  j["min_overlap"] = oracle.min_overlap;
  j["fill_radius"] = oracle.fill_radius;
  j["num_classes"] = oracle.num_classes;
  return j;
}

const std::vector<std::string>& SyntheticPresetNames() { return kPresetNames; }

SyntheticNetworkOptions SyntheticPreset(const std::string& name, const std::string& source) {
  const auto it = std::find(kPresetNames.begin(), kPresetNames.end(), name);
  if (it == kPresetNames.end()) {
    throw InputError(source, "preset", "expected one of oracle, clean, typical, hard, got '" + name + "'");
  }
  const size_t idx = static_cast<size_t>(it - kPresetNames.begin());
  SyntheticNetworkOptions o;
  for (const Param& p : kParams) o.*p.field = p.preset[idx];
  o.Check();
  return o;
}

std::vector<std::string> SyntheticParameterNames() {
  std::vector<std::string> names = {"seed"};
  for (const Param& p : kParams) names.emplace_back(p.name);
  for (const char* n : {"reference_truncation", "min_overlap", "fill_radius", "num_classes"})
    names.emplace_back(n);
  return names;
}

void ApplySyntheticOverrides(const std::string& text, SyntheticNetworkOptions* options,
                             const std::string& source) {
  CPSIM_CHECK(options != nullptr, "options");
  SyntheticNetworkOptions o = *options;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string item = Trim(text.substr(start, comma - start));
    start = comma + 1;
    if (item.empty()) {
      if (comma == text.size()) break;
      throw InputError(source, "", "expected key=value pairs separated by single commas, got an empty item");
    }
    const size_t eq = item.find('=');
    if (eq == std::string::npos) {
      throw InputError(source, "key '" + item + "'", "expected key=value");
    }
    const std::string key = Trim(item.substr(0, eq));
    const std::string value = Trim(item.substr(eq + 1));
    bool found = false;
    for (const Param& p : kParams) {
      if (key == p.name) {
        const double d = ParseDouble(value, source, key);
        if (!(d >= p.lo && d <= p.hi))
          Bad(source, key, "a value in [" + Num(p.lo) + ", " + Num(p.hi) + "], got " + value);
        o.*p.field = d;
        found = true;
      }
    }
    if (found) continue;
    if (key == "seed") {
      if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos || value.size() > 20) {
        Bad(source, key, "a non-negative integer, got '" + value + "'");
      }
      errno = 0;
      const unsigned long long s = std::strtoull(value.c_str(), nullptr, 10);
      if (errno == ERANGE) Bad(source, key, "an integer below 2^64, got '" + value + "'");
      o.seed = s;
    } else if (key == "reference_truncation") {
      if (value == "true" || value == "1") {
        o.oracle.reference_truncation = true;
      } else if (value == "false" || value == "0") {
        o.oracle.reference_truncation = false;
      } else {
        Bad(source, key, "true, false, 1 or 0, got '" + value + "'");
      }
    } else if (key == "min_overlap") {
      const double d = ParseDouble(value, source, key);
      if (!(d > 0.0 && d < 1.0)) Bad(source, key, "a value in (0, 1), got " + value);
      o.oracle.min_overlap = d;
    } else if (key == "fill_radius") {
      o.oracle.fill_radius = static_cast<int>(ParseInteger(value, source, key, -1, 64));
    } else if (key == "num_classes") {
      o.oracle.num_classes = static_cast<int>(ParseInteger(value, source, key, 1, 1000));
    } else {
      std::string list;
      for (const auto& n : SyntheticParameterNames()) list += (list.empty() ? "" : ", ") + n;
      throw InputError(source, "key '" + key + "'",
                       "expected one of the known parameters (" + list + "); unknown key");
    }
  }
  try {
    o.Check();
  } catch (const InputError& e) {
    throw InputError(source, e.location(), e.expectation());
  }
  *options = o;
}

std::vector<std::string> SyntheticErrorParameterNames() {
  std::vector<std::string> names;
  for (const Param& p : kParams) names.emplace_back(p.name);
  return names;
}

namespace {

const Param* FindParam(const std::string& name) {
  for (const Param& p : kParams) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

}  // namespace

double GetSyntheticParameter(const SyntheticNetworkOptions& options, const std::string& name) {
  const Param* p = FindParam(name);
  CPSIM_CHECK(p != nullptr, "unknown synthetic parameter " + name);
  return options.*(p->field);
}

void SetSyntheticParameter(SyntheticNetworkOptions* options, const std::string& name, double value) {
  const Param* p = FindParam(name);
  CPSIM_CHECK(p != nullptr && options != nullptr, "unknown synthetic parameter " + name);
  options->*(p->field) = value;
}

std::pair<double, double> SyntheticParameterRange(const std::string& name) {
  const Param* p = FindParam(name);
  CPSIM_CHECK(p != nullptr, "unknown synthetic parameter " + name);
  return {p->lo, p->hi};
}

// ---------------------------------------------------------------------------
// Preset files.

namespace {

constexpr char kPresetFormat[] = "cpsim-synthetic-preset";
constexpr int kPresetVersion = 1;

std::string At(const YAML::Mark& m, const std::string& key) {
  std::string s =
      std::to_string(m.line < 0 ? 1 : m.line + 1) + ":" + std::to_string(m.column < 0 ? 1 : m.column + 1);
  if (!key.empty()) s += " (key '" + key + "')";
  return s;
}

std::string Shown(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsMap()) return "a mapping";
  if (n.IsSequence()) return "a list";
  std::string v = n.Scalar();
  if (v.size() > 40) v = v.substr(0, 37) + "...";
  return "'" + v + "'";
}

// The entries of a mapping node, refusing non-scalar and repeated keys.
std::vector<std::pair<std::string, YAML::Node>> MapEntries(const YAML::Node& node, const std::string& source,
                                                           const std::string& path) {
  if (!node.IsMap())
    throw InputError(source, At(node.Mark(), path), "expected a mapping of keys, got " + Shown(node));
  std::vector<std::pair<std::string, YAML::Node>> out;
  std::set<std::string> seen;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string key_path = path.empty() ? "" : path + ".";
    if (!it->first.IsScalar()) {
      throw InputError(source, At(it->first.Mark(), path), "expected plain keys, got " + Shown(it->first));
    }
    const std::string k = it->first.Scalar();
    if (!seen.insert(k).second)
      throw InputError(source, At(it->first.Mark(), key_path + k), "expected each key once");
    out.emplace_back(k, it->second);
  }
  return out;
}

std::string ScalarText(const YAML::Node& n, const std::string& source, const std::string& key,
                       const char* what) {
  if (!n.IsScalar())
    throw InputError(source, At(n.Mark(), key), std::string("expected ") + what + ", got " + Shown(n));
  return n.Scalar();
}

double ScalarNumber(const YAML::Node& n, const std::string& source, const std::string& key) {
  const std::string v = ScalarText(n, source, key, "a number");
  errno = 0;
  char* end = nullptr;
  const double d = v.empty() ? 0.0 : std::strtod(v.c_str(), &end);
  if (v.empty() || end != v.c_str() + v.size() || errno == ERANGE || !std::isfinite(d) ||
      v.find_first_of("xXnNiI") != std::string::npos) {
    throw InputError(source, At(n.Mark(), key), "expected a finite number, got " + Shown(n));
  }
  return d;
}

// Comment lines and blank lines are skipped; true iff the first other line is the format line.
bool FirstLineIsFormat(const std::string& text) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    return t == std::string("format: ") + kPresetFormat;
  }
  return false;
}

}  // namespace

bool LooksLikeSyntheticPresetFile(const std::string& text) { return FirstLineIsFormat(text); }

namespace {

// Counts YAML documents with the event parser (not LoadAll, which loops on some inputs).
struct DocumentCounter : YAML::EventHandler {
  int* n;
  explicit DocumentCounter(int* count) : n(count) {}
  void OnDocumentStart(const YAML::Mark&) override { ++*n; }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
  }
  void OnMapEnd() override {}
};

// The one YAML document of a preset file (a mapping is checked later).
YAML::Node LoadPresetDocument(const std::string& text, const std::string& source) {
  YAML::Node doc;
  int documents = 0;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    DocumentCounter counter(&documents);
    for (int k = 0; k < 2 && parser.HandleNextDocument(counter); ++k) {
    }
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(source, At(e.mark, ""), "expected valid YAML (" + e.msg + ")");
  }
  if (documents > 1) throw InputError(source, "", "expected one YAML document, got more");
  if (!doc.IsDefined() || doc.IsNull()) {
    throw InputError(source, "1:1",
                     "expected a synthetic-network preset (format: " + std::string(kPresetFormat) + ")");
  }
  return doc;
}

// The top-level keys: format and version checked, description and base into
// `out`, the parameters and uncertainty mappings returned (nullptr: absent).
struct PresetSections {
  YAML::Node parameters;
  YAML::Node uncertainty;
  bool has_parameters = false, has_uncertainty = false;
};

PresetSections ReadTopLevel(const YAML::Node& doc, const std::string& source, SyntheticPresetFile* out) {
  PresetSections sections;
  bool has_format = false, has_version = false;
  for (const auto& [key, value] : MapEntries(doc, source, "")) {
    if (key == "format") {
      if (ScalarText(value, source, key, "a string") != kPresetFormat) {
        throw InputError(source, At(value.Mark(), key),
                         std::string("expected '") + kPresetFormat + "', got " + Shown(value));
      }
      has_format = true;
    } else if (key == "version") {
      if (ScalarText(value, source, key, "an integer") != std::to_string(kPresetVersion)) {
        throw InputError(source, At(value.Mark(), key),
                         "expected version " + std::to_string(kPresetVersion) + ", got " + Shown(value));
      }
      has_version = true;
    } else if (key == "description") {
      out->description = ScalarText(value, source, key, "a string");
    } else if (key == "base") {
      out->base = ScalarText(value, source, key, "a preset name");
      if (std::find(kPresetNames.begin(), kPresetNames.end(), out->base) == kPresetNames.end()) {
        throw InputError(source, At(value.Mark(), key),
                         "expected one of oracle, clean, typical, hard, got " + Shown(value));
      }
    } else if (key == "parameters") {
      sections.parameters = value;
      sections.has_parameters = true;
    } else if (key == "uncertainty") {
      sections.uncertainty = value;
      sections.has_uncertainty = true;
    } else {
      throw InputError(
          source, At(value.Mark(), key),
          "expected one of the keys format, version, description, base, parameters, uncertainty; "
          "unknown key");
    }
  }
  if (!has_format)
    throw InputError(source, "key 'format'", std::string("expected 'format: ") + kPresetFormat + "'");
  if (!has_version)
    throw InputError(source, "key 'version'", "expected 'version: " + std::to_string(kPresetVersion) + "'");
  if (!sections.has_parameters)
    throw InputError(source, "key 'parameters'", "expected a mapping of error-model parameters");
  return sections;
}

// The 'parameters' mapping over the base preset's options (every parameter
// when there is no base).
void ReadParameters(const YAML::Node& parameters, const std::string& source, SyntheticPresetFile* out) {
  out->options = SyntheticPreset(out->base.empty() ? "typical" : out->base, source);
  std::string known;
  for (const Param& p : kParams) known += (known.empty() ? "" : ", ") + std::string(p.name);
  for (const auto& [key, value] : MapEntries(parameters, source, "parameters")) {
    const std::string path = "parameters." + key;
    const Param* p = FindParam(key);
    if (p == nullptr) {
      throw InputError(source, At(value.Mark(), path),
                       "expected an error-model parameter (" + known + "); unknown key");
    }
    const double d = ScalarNumber(value, source, path);
    if (!(d >= p->lo && d <= p->hi)) {
      throw InputError(source, At(value.Mark(), path),
                       "expected a value in [" + Num(p->lo) + ", " + Num(p->hi) + "], got " + Shown(value));
    }
    out->options.*(p->field) = d;
    out->listed.push_back(key);
  }
  if (out->base.empty()) {
    for (const Param& p : kParams) {
      if (std::find(out->listed.begin(), out->listed.end(), p.name) == out->listed.end()) {
        throw InputError(source, "key 'parameters." + std::string(p.name) + "'",
                         "expected every error-model parameter when there is no 'base' preset; missing");
      }
    }
  }
  if (out->options.fp_score_max < out->options.fp_score_min) {
    throw InputError(source, "key 'parameters.fp_score_max'",
                     "expected a value >= fp_score_min (" + Num(out->options.fp_score_min) + ")");
  }
}

// The 'uncertainty' mapping: a standard error >= 0 per listed parameter.
void ReadUncertainty(const YAML::Node& uncertainty, const std::string& source, SyntheticPresetFile* out) {
  for (const auto& [key, value] : MapEntries(uncertainty, source, "uncertainty")) {
    const std::string path = "uncertainty." + key;
    if (std::find(out->listed.begin(), out->listed.end(), key) == out->listed.end()) {
      throw InputError(source, At(value.Mark(), path), "expected a parameter listed under 'parameters'");
    }
    const double d = ScalarNumber(value, source, path);
    if (!(d >= 0.0))
      throw InputError(source, At(value.Mark(), path), "expected a standard error >= 0, got " + Shown(value));
    out->uncertainty.emplace_back(key, d);
  }
}

}  // namespace

SyntheticPresetFile ParseSyntheticPresetFile(const std::string& text, const std::string& source) {
  const YAML::Node doc = LoadPresetDocument(text, source);
  SyntheticPresetFile out;
  const PresetSections sections = ReadTopLevel(doc, source, &out);
  ReadParameters(sections.parameters, source, &out);
  if (sections.has_uncertainty) ReadUncertainty(sections.uncertainty, source, &out);
  try {
    out.options.Check();
  } catch (const InputError& e) {
    throw InputError(source, e.location(), e.expectation());
  }
  return out;
}

SyntheticPresetFile ReadSyntheticPresetFile(const std::filesystem::path& file) {
  const std::string text = ReadFileBytes(file, kMaxSceneBytes, "a synthetic-network preset file (YAML)");
  return ParseSyntheticPresetFile(text, DisplayPath(file));
}

std::string SyntheticPresetFileText(const SyntheticPresetFile& preset) {
  std::ostringstream os;
  os << "# cpsim synthetic-network preset (docs/formats.md, docs/synthetic-network.md).\n"
     << "# Use: --heads synthetic:FILE\n"
     << "format: " << kPresetFormat << "\n"
     << "version: " << kPresetVersion << "\n";
  if (!preset.description.empty()) os << "description: " << OrderedJson(preset.description).dump() << "\n";
  os << "parameters:\n";
  for (const Param& p : kParams) {
    os << "  " << p.name << ": " << FormatShortest(preset.options.*(p.field));
    for (const auto& [k, c] : preset.comments) {
      if (k == p.name && !c.empty()) os << "  # " << c;
    }
    os << "\n";
  }
  if (!preset.uncertainty.empty()) {
    os << "uncertainty:  # standard errors of the fitted parameters\n";
    for (const Param& p : kParams) {
      for (const auto& [k, se] : preset.uncertainty) {
        if (k == p.name) os << "  " << p.name << ": " << FormatShortest(se) << "\n";
      }
    }
  }
  return os.str();
}

SyntheticNetwork::SyntheticNetwork(SyntheticNetworkOptions options) : options_(std::move(options)) {
  options_.Check();
}

namespace {

Vec2 ClampToGrid(const Vec2& p, int gw, int gh) {
  // Keep floor(p) a valid cell.
  return {std::clamp(p.x(), 0.0, std::nextafter(static_cast<double>(gw), 0.0)),
          std::clamp(p.y(), 0.0, std::nextafter(static_cast<double>(gh), 0.0))};
}

// The seeds of one object's draws: SeedFor(seed, purpose, {scene, frame seed,
// frame index, instance id}).
struct ObjectSeeds {
  std::uint64_t seed = 0, scene = 0, fseed = 0, findex = 0, id = 0;
  Rng For(const char* purpose) const { return Rng(SeedFor(seed, purpose, {scene, fseed, findex, id})); }
};

// Centre miss, confidence, centre peak position and box size.
void PerturbCentre(const Opt& o, const ObjectAnnotation& ann, const ObjectSeeds& seeds, int gw, int gh,
                   ObjectTarget* t) {
  const double w = t->box.Width(), h = t->box.Height();
  const double vis = std::clamp(ann.visible_fraction, 0.0, 1.0);
  const double trunc = std::clamp(ann.truncation_fraction, 0.0, 1.0);
  const double smallness = std::clamp(1.0 - std::sqrt(w * h) / o.small_size, 0.0, 1.0);
  {  // Centre miss.
    Rng r = seeds.For("synthetic.miss");
    const double u = r.Uniform();
    const double keep = (1.0 - o.miss_base) * (1.0 - o.miss_occluded * (1.0 - vis)) *
                        (1.0 - o.miss_truncated * trunc) * (1.0 - o.miss_small * smallness);
    if (u < 1.0 - keep) t->has_peak = false;
  }
  {  // Confidence.
    Rng r = seeds.For("synthetic.score");
    const double n = r.Normal();
    t->peak = std::clamp(o.score_mean - o.score_occluded * (1.0 - vis) + o.score_sigma * n, o.score_min, 1.0);
  }
  {  // Centre peak position (hps_origin stays at the true integer cell).
    Rng r = seeds.For("synthetic.center");
    const double nx = r.Normal(), ny = r.Normal();
    if (o.center_sigma > 0.0) {
      t->peak_center = ClampToGrid(t->center + o.center_sigma * Vec2(nx, ny), gw, gh);
    }
  }
  {  // Box size.
    Rng r = seeds.For("synthetic.wh");
    const double nx = r.Normal(), ny = r.Normal();
    if (o.wh_sigma > 0.0)
      t->wh = Vec2(t->wh.x() * std::exp(o.wh_sigma * nx), t->wh.y() * std::exp(o.wh_sigma * ny));
  }
}

// Yaw confusion: channel j of the displacement (hm_hp) heads shows physical
// corner disp[j] (hm[j]).
struct YawSources {
  std::array<int, kNumVertices> disp{}, hm{};
};

YawSources YawConfusion(const Opt& o, const ObjectAnnotation& ann, const ObjectSeeds& seeds,
                        ObjectTarget* t) {
  YawSources src;
  for (int j = 0; j < kNumVertices; ++j)
    src.disp[static_cast<size_t>(j)] = src.hm[static_cast<size_t>(j)] = j;
  Rng r = seeds.For("synthetic.yaw");
  const double u1 = r.Uniform(), u2 = r.Uniform();
  const double dx = ann.dims.x(), dz = ann.dims.z();
  const bool qualifies = std::abs(dx - dz) < o.yaw_flip_tolerance * std::max(dx, dz);
  if (qualifies && u1 < o.yaw_flip) {
    t->yaw_flipped = true;
    // 180 degrees about the object y axis: (x, y, z) -> (-x, y, -z), i.e. vertex j -> j ^ 0b101.
    for (int j = 0; j < kNumVertices; ++j) src.disp[static_cast<size_t>(j)] = j ^ 5;
    if (u2 < o.yaw_flip_heatmap) {
      for (int j = 0; j < kNumVertices; ++j) src.hm[static_cast<size_t>(j)] = j ^ 5;
    }
  }
  return src;
}

// Displacement error proportional to the object's size.
void PerturbDisplacement(const Opt& o, const ObjectSeeds& seeds, const YawSources& src, ObjectTarget* t) {
  const double size = std::max(t->box.Width(), t->box.Height());
  Rng r = seeds.For("synthetic.disp");
  const std::array<Vec2, kNumVertices> truth = t->displacement;
  for (int j = 0; j < kNumVertices; ++j) {
    const double nx = r.Normal(), ny = r.Normal();
    Vec2 d = truth[static_cast<size_t>(src.disp[static_cast<size_t>(j)])];
    if (o.disp_sigma > 0.0) d += o.disp_sigma * size * Vec2(nx, ny);
    t->displacement[static_cast<size_t>(j)] = d;
  }
}

// Vertex heatmap peaks: missing, weak, spurious outside the image, displaced.
void PerturbVertices(const Opt& o, const ObjectAnnotation& ann, const ObjectSeeds& seeds,
                     const YawSources& src, int gw, int gh, ObjectTarget* t) {
  const std::array<VertexTarget, kNumVertices> truth = t->vertices;
  for (int j = 0; j < kNumVertices; ++j) {
    Rng r(SeedFor(o.seed, "synthetic.vertex",
                  {seeds.scene, seeds.fseed, seeds.findex, seeds.id, static_cast<std::uint64_t>(j)}));
    const double nx = r.Normal(), ny = r.Normal(), ns = r.Normal();
    const double u_miss = r.Uniform(), u_out = r.Uniform();
    const size_t s = static_cast<size_t>(src.hm[static_cast<size_t>(j)]);
    const KeypointFlags& f = ann.keypoint_flags[s + 1];
    VertexTarget v = truth[s];
    double height = std::clamp(o.vertex_score_mean + o.vertex_score_sigma * ns, 0.0, 1.0);
    const bool flagged = f.occluded || f.self_occluded || !f.supported;
    if (v.has_peak) {
      const double keep = (1.0 - o.missing_base) * (1.0 - (f.occluded ? o.missing_occluded : 0.0)) *
                          (1.0 - (f.self_occluded ? o.missing_self_occluded : 0.0)) *
                          (1.0 - (!f.supported ? o.missing_unsupported : 0.0));
      if (u_miss < 1.0 - keep) v.has_peak = false;
      if (flagged) height *= o.weak_factor;
    } else if (!t->vertex_in_image[s] && t->vertex_in_grid[s]) {
      v.has_peak = u_out < o.outside_peak;
      height *= o.weak_factor;
    }
    v.peak = height;
    if (o.vertex_sigma > 0.0) v.position = ClampToGrid(v.position + o.vertex_sigma * Vec2(nx, ny), gw, gh);
    t->vertices[static_cast<size_t>(j)] = v;
  }
}

// Relative dims with a log-normal error per axis (larger on thin axes).
void PerturbDims(const Opt& o, const ObjectAnnotation& ann, const ObjectSeeds& seeds, ObjectTarget* t) {
  Rng r = seeds.For("synthetic.dims");
  const double n[3] = {r.Normal(), r.Normal(), r.Normal()};
  if (o.dims_sigma > 0.0 && ann.dims.minCoeff() > 0.0) {
    Vec3 d = ann.dims;
    const double dmax = d.maxCoeff();
    for (int a = 0; a < 3; ++a) {
      const double s = o.dims_sigma * std::min(4.0, std::pow(dmax / ann.dims[a], o.dims_thin_power));
      d[a] *= std::exp(s * n[a]);
    }
    t->scale = RelativeDims(d);
  }
}

// False positive k: near a true object (a copy of its keypoints about a shifted
// centre) or anywhere (a box-like keypoint set).
ObjectTarget FalsePositive(const Opt& o, const std::vector<ObjectTarget>& targets, size_t num_true, Rng& r,
                           int gw, int gh) {
  const double u_near = r.Uniform();
  const std::uint32_t pick = num_true > 0 ? r.UniformInt(static_cast<std::uint32_t>(num_true)) : 0;
  const double n1 = r.Normal(), n2 = r.Normal(), n3 = r.Normal(), n4 = r.Normal();
  const double u_score = r.Uniform(), ux = r.Uniform(), uy = r.Uniform(), uw = r.Uniform(), uh = r.Uniform();
  ObjectTarget fp;
  fp.false_positive = true;
  fp.class_id = 0;
  fp.peak = o.fp_score_min + (o.fp_score_max - o.fp_score_min) * u_score;
  if (num_true > 0 && u_near < o.fp_near_object) {
    const ObjectTarget& near = targets[pick];
    const double size = std::max(near.box.Width(), near.box.Height());
    fp.center = ClampToGrid(near.center + 0.5 * size * Vec2(n1, n2), gw, gh);
    fp.wh = Vec2(near.box.Width() * std::exp(0.3 * n3), near.box.Height() * std::exp(0.3 * n4));
    for (int j = 0; j < kNumVertices; ++j) {
      fp.displacement[static_cast<size_t>(j)] =
          near.displacement[static_cast<size_t>(j)] - near.center + fp.center;
    }
    fp.scale = near.scale;
  } else {
    fp.center = ClampToGrid(Vec2(ux * gw, uy * gh), gw, gh);
    const double side = std::max(4.0, 0.3 * std::min(gw, gh));
    fp.wh = Vec2(4.0 + (side - 4.0) * uw, 4.0 + (side - 4.0) * uh);
    // A box-like keypoint set: the front face is the box, the back face shifted by a quarter.
    for (int j = 0; j < kNumVertices; ++j) {
      const double sx = (j & 4) ? 0.5 : -0.5, sy = (j & 2) ? -0.5 : 0.5, back = (j & 1) ? 0.0 : 0.25;
      fp.displacement[static_cast<size_t>(j)] =
          fp.center + Vec2((sx * 0.75 + back * 0.5) * fp.wh.x(), (sy * 0.75 - back * 0.5) * fp.wh.y());
    }
    fp.scale = Vec3::Ones();
  }
  fp.box = Box2{fp.center.x() - 0.5 * fp.wh.x(), fp.center.y() - 0.5 * fp.wh.y(),
                fp.center.x() + 0.5 * fp.wh.x(), fp.center.y() + 0.5 * fp.wh.y()};
  fp.peak_center = fp.center;
  fp.hps_origin = Vec2(std::floor(fp.center.x()), std::floor(fp.center.y()));
  fp.radius = std::max(
      0, static_cast<int>(GaussianRadius(std::ceil(fp.wh.y()), std::ceil(fp.wh.x()), o.oracle.min_overlap)));
  return fp;
}

}  // namespace

std::vector<ObjectTarget> SyntheticNetwork::Targets(const FrameAnnotation& frame,
                                                    const LetterboxTransform& transform) const {
  const Opt& o = options_;
  std::vector<ObjectTarget> targets = OracleTargets(frame, transform, o.oracle);
  const std::uint64_t scene = HashString(frame.scene);
  const std::uint64_t fseed = frame.seed;
  const auto findex = static_cast<std::uint64_t>(frame.frame_index);
  const int gw = transform.grid_width(), gh = transform.grid_height();

  for (ObjectTarget& t : targets) {
    const ObjectAnnotation& ann = frame.objects[static_cast<size_t>(t.object_index)];
    const auto id = static_cast<std::uint64_t>(static_cast<std::int64_t>(ann.instance_id));
    const ObjectSeeds seeds{o.seed, scene, fseed, findex, id};
    PerturbCentre(o, ann, seeds, gw, gh, &t);
    const YawSources src = YawConfusion(o, ann, seeds, &t);
    PerturbDisplacement(o, seeds, src, &t);
    PerturbVertices(o, ann, seeds, src, gw, gh, &t);
    PerturbDims(o, ann, seeds, &t);
  }

  // False positives.
  const size_t num_true = targets.size();
  Rng count_rng(SeedFor(o.seed, "synthetic.fp_count", {scene, fseed, findex}));
  const int count = Poisson(count_rng, o.fp_rate);
  for (int k = 0; k < count; ++k) {
    Rng r(SeedFor(o.seed, "synthetic.fp", {scene, fseed, findex, static_cast<std::uint64_t>(k)}));
    targets.push_back(FalsePositive(o, targets, num_true, r, gw, gh));
  }
  return targets;
}

Heads SyntheticNetwork::Run(const FrameAnnotation& frame, const LetterboxTransform& transform) const {
  const Opt& o = options_;
  Heads heads = PaintTargets(Targets(frame, transform), transform, o.oracle);
  if (o.heatmap_noise > 0.0) {
    const std::uint64_t scene = HashString(frame.scene);
    const auto findex = static_cast<std::uint64_t>(frame.frame_index);
    auto noise = [&](Tensor3f& map, std::uint64_t channel_base) {
      for (int c = 0; c < map.channels(); ++c) {
        Rng r(SeedFor(o.seed, "synthetic.noise",
                      {scene, frame.seed, findex, channel_base + static_cast<std::uint64_t>(c)}));
        float* p = map.channel(c);
        for (size_t k = 0; k < map.plane_size(); ++k) {
          p[k] = std::max(p[k], static_cast<float>(o.heatmap_noise * r.Uniform()));
        }
      }
    };
    noise(heads.hm, 0);
    noise(heads.hm_hp, 1000);
  }
  return heads;
}

}  // namespace cpsim
