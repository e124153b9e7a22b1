#include "sim/scene/yaml_reader.h"

#include <charconv>
#include <cmath>

#include "pipeline/core/error.h"

namespace cpsim::sim::internal {
namespace {

std::string Shorten(std::string s) {
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

bool IsPlain(const YAML::Node& v) { return v.Tag() == "?" || v.Tag().empty(); }

}  // namespace

std::string Where(const YAML::Mark& mark, const std::string& path) {
  const int line = mark.line < 0 ? 1 : mark.line + 1;
  const int column = mark.column < 0 ? 1 : mark.column + 1;
  std::string s = std::to_string(line) + ":" + std::to_string(column);
  if (!path.empty()) s += " (key '" + path + "')";
  return s;
}

std::string Describe(const YAML::Node& v) {
  if (!v.IsDefined() || v.IsNull()) return "nothing (null)";
  if (v.IsSequence()) return "a list";
  if (v.IsMap()) return "a mapping";
  return (IsPlain(v) ? "'" : "the quoted string '") + Shorten(v.Scalar()) + "'";
}

YamlMap::YamlMap(const YAML::Node& node, std::string path, std::string source, YAML::Mark mark,
                 MarkTable* marks)
    : node_(node), path_(std::move(path)), source_(std::move(source)), mark_(mark), marks_(marks) {
  if (!node.IsDefined() || node.IsNull()) return;
  mark_ = node.Mark();
  if (!node.IsMap()) FailAt(node.Mark(), path_, "a mapping of keys, got " + Describe(node));
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (!it->first.IsScalar()) FailAt(it->first.Mark(), path_, "plain keys, got " + Describe(it->first));
    entries_.emplace_back(it->first.Scalar(), it->second);
    key_marks_.push_back(it->first.Mark());
  }
  if (marks_ != nullptr && !path_.empty()) marks_->emplace(path_, mark_);
}

const YAML::Node* YamlMap::Find(const std::string& key) const {
  for (const auto& [k, v] : entries_) {
    if (k == key) {
      used_.insert(key);
      return &v;
    }
  }
  return nullptr;
}

bool YamlMap::Has(const std::string& key) const {
  for (const auto& e : entries_) {
    if (e.first == key) return true;
  }
  return false;
}

std::string YamlMap::PathOf(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

YAML::Mark YamlMap::MarkOf(const std::string& key) const {
  for (const auto& [k, v] : entries_) {
    if (k == key) return v.Mark();
  }
  return mark_;
}

void YamlMap::FailAt(const YAML::Mark& mark, const std::string& path, const std::string& expectation) const {
  throw InputError(source_, Where(mark, path), "expected " + expectation);
}

void YamlMap::Fail(const std::string& key, const std::string& expectation) const {
  FailAt(MarkOf(key), PathOf(key), expectation);
}

double YamlMap::ScalarNumber(const YAML::Node& v, const std::string& path) const {
  if (!v.IsScalar() || !IsPlain(v)) FailAt(v.Mark(), path, "a number, got " + Describe(v));
  std::string s = v.Scalar();
  if (!s.empty() && s[0] == '+') s = s.substr(1);
  double x = 0.0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
    FailAt(v.Mark(), path, "a number, got " + Describe(v));
  }
  if (!std::isfinite(x)) FailAt(v.Mark(), path, "a finite number, got " + Describe(v));
  if (marks_ != nullptr) marks_->emplace(path, v.Mark());
  return x;
}

long long YamlMap::ScalarInt(const YAML::Node& v, const std::string& path) const {
  if (!v.IsScalar() || !IsPlain(v)) FailAt(v.Mark(), path, "an integer, got " + Describe(v));
  std::string s = v.Scalar();
  if (!s.empty() && s[0] == '+') s = s.substr(1);
  long long x = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (ec == std::errc::result_out_of_range)
    FailAt(v.Mark(), path, "an integer of at most 18 digits, got " + Describe(v));
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
    FailAt(v.Mark(), path, "an integer, got " + Describe(v));
  }
  if (marks_ != nullptr) marks_->emplace(path, v.Mark());
  return x;
}

void YamlMap::Number(const std::string& key, double* out) {
  if (const YAML::Node* v = Find(key)) *out = ScalarNumber(*v, PathOf(key));
}

void YamlMap::Int(const std::string& key, int* out) {
  if (const YAML::Node* v = Find(key)) {
    const long long x = ScalarInt(*v, PathOf(key));
    if (x < -2147483647LL || x > 2147483647LL)
      FailAt(v->Mark(), PathOf(key), "a 32-bit integer, got " + Describe(*v));
    *out = static_cast<int>(x);
  }
}

void YamlMap::Uint64(const std::string& key, std::uint64_t* out) {
  if (const YAML::Node* v = Find(key)) {
    if (!v->IsScalar() || !IsPlain(*v)) Fail(key, "a non-negative integer, got " + Describe(*v));
    const std::string& s = v->Scalar();
    std::uint64_t x = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
      Fail(key, "a non-negative integer below 2^64, got " + Describe(*v));
    }
    if (marks_ != nullptr) marks_->emplace(PathOf(key), v->Mark());
    *out = x;
  }
}

void YamlMap::Bool(const std::string& key, bool* out) {
  if (const YAML::Node* v = Find(key)) {
    const std::string s = v->IsScalar() && IsPlain(*v) ? v->Scalar() : std::string();
    if (s == "true" || s == "True" || s == "TRUE") {
      *out = true;
    } else if (s == "false" || s == "False" || s == "FALSE") {
      *out = false;
    } else {
      Fail(key, "true or false, got " + Describe(*v));
    }
    if (marks_ != nullptr) marks_->emplace(PathOf(key), v->Mark());
  }
}

void YamlMap::String(const std::string& key, std::string* out) {
  if (const YAML::Node* v = Find(key)) {
    if (!v->IsScalar()) Fail(key, "a string, got " + Describe(*v));
    if (marks_ != nullptr) marks_->emplace(PathOf(key), v->Mark());
    *out = v->Scalar();
  }
}

void YamlMap::Enum(const std::string& key, const std::vector<std::string>& allowed, std::string* out) {
  if (!Has(key)) return;
  std::string s;
  String(key, &s);
  for (const std::string& a : allowed) {
    if (a == s) {
      *out = s;
      return;
    }
  }
  std::string list;
  for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
  Fail(key, "one of " + list + ", got '" + Shorten(s) + "'");
}

void YamlMap::RangeOf(const std::string& key, Range* out) {
  const YAML::Node* v = Find(key);
  if (v == nullptr) return;
  const std::string path = PathOf(key);
  if (v->IsSequence()) {
    if (v->size() != 2)
      FailAt(v->Mark(), path,
             "a number or a list [lo, hi] of two numbers, got a list of " + std::to_string(v->size()));
    const double lo = ScalarNumber((*v)[0], path + "[0]"), hi = ScalarNumber((*v)[1], path + "[1]");
    if (marks_ != nullptr) (*marks_)[path] = v->Mark();
    *out = Range{lo, hi};
  } else if (v->IsScalar()) {
    const double x = ScalarNumber(*v, path);
    *out = Range{x, x};
  } else {
    FailAt(v->Mark(), path, "a number or a list [lo, hi], got " + Describe(*v));
  }
}

void YamlMap::IntRangeOf(const std::string& key, long long* lo, long long* hi) {
  const YAML::Node* v = Find(key);
  if (v == nullptr) return;
  const std::string path = PathOf(key);
  if (v->IsSequence()) {
    if (v->size() != 2)
      FailAt(v->Mark(), path,
             "an integer or a list [lo, hi] of two integers, got a list of " + std::to_string(v->size()));
    *lo = ScalarInt((*v)[0], path + "[0]");
    *hi = ScalarInt((*v)[1], path + "[1]");
    if (marks_ != nullptr) (*marks_)[path] = v->Mark();
  } else if (v->IsScalar()) {
    *lo = *hi = ScalarInt(*v, path);
  } else {
    FailAt(v->Mark(), path, "an integer or a list [lo, hi], got " + Describe(*v));
  }
}

void YamlMap::StringList(const std::string& key, std::vector<std::string>* out) {
  const YAML::Node* v = Find(key);
  if (v == nullptr) return;
  const std::string path = PathOf(key);
  if (!v->IsSequence()) FailAt(v->Mark(), path, "a list of strings, got " + Describe(*v));
  if (marks_ != nullptr) (*marks_)[path] = v->Mark();
  std::vector<std::string> items;
  for (std::size_t i = 0; i < v->size(); ++i) {
    const YAML::Node e = (*v)[i];
    const std::string ep = path + "[" + std::to_string(i) + "]";
    if (!e.IsScalar()) FailAt(e.Mark(), ep, "a string, got " + Describe(e));
    if (marks_ != nullptr) (*marks_)[ep] = e.Mark();
    items.push_back(e.Scalar());
  }
  *out = std::move(items);
}

void YamlMap::WeightMap(const std::string& key, const std::vector<std::string>& allowed,
                        std::map<std::string, double>* out) {
  if (!Has(key)) return;
  YamlMap m = Child(key);
  std::map<std::string, double> w;
  for (const std::string& name : allowed) w[name] = 0.0;
  for (const std::string& name : m.Keys()) {
    if (w.count(name) == 0) continue;  // reported by Finish() as unknown
    m.Number(name, &w[name]);
  }
  m.Finish();
  *out = std::move(w);
}

YamlMap YamlMap::Child(const std::string& key) {
  const YAML::Node* v = Find(key);
  if (v == nullptr) return YamlMap(YAML::Node(), PathOf(key), source_, mark_, marks_);
  if (v->IsNull()) {
    // "key:" with nothing after it: an empty section.
    return YamlMap(YAML::Node(), PathOf(key), source_, v->Mark(), marks_);
  }
  return YamlMap(*v, PathOf(key), source_, v->Mark(), marks_);
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  for (const auto& e : entries_) keys.push_back(e.first);
  return keys;
}

void YamlMap::Finish() const {
  std::set<std::string> seen;
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const std::string& k = entries_[i].first;
    if (!seen.insert(k).second)
      FailAt(key_marks_[i], PathOf(k), "each key once, got a duplicate '" + k + "'");
  }
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const std::string& k = entries_[i].first;
    if (used_.count(k) == 0) {
      FailAt(key_marks_[i], PathOf(k),
             "a known key" + (path_.empty() ? std::string() : " of '" + path_ + "'") + ", got unknown key '" +
                 Shorten(k) + "' (docs/scene-format.md lists the keys)");
    }
  }
}

}  // namespace cpsim::sim::internal
