// Strict reading of YAML mappings for scene files (internal to sim/scene).
//
// Every accessor checks the YAML type (numbers are plain, finite scalars;
// integers have no fraction; booleans are true/false; strings are scalars) and
// records the mark of each key path it read, so that later validation errors
// ("key 'camera.elevation_deg'") can be reported at their line and column.
// Finish() rejects keys no accessor asked for (Mitsuba/pbrt "unused parameter").
#pragma once

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "sim/scene/categories.h"

namespace cpsim::sim::internal {

// "<line>:<column> (key '<path>')", 1-based.
std::string Where(const YAML::Mark& mark, const std::string& path);

// Marks by key path ("camera.sequence.frames", "materials.images[1]").
using MarkTable = std::map<std::string, YAML::Mark>;

class YamlMap {
 public:
  // `node` may be undefined/null (an absent section: every accessor returns its
  // default); otherwise it must be a mapping. `mark` locates the node (or, when
  // absent, its parent) for errors about the mapping itself.
  YamlMap(const YAML::Node& node, std::string path, std::string source, YAML::Mark mark, MarkTable* marks);

  bool Has(const std::string& key) const;
  std::string PathOf(const std::string& key) const;
  YAML::Mark MarkOf(const std::string& key) const;  // the value's mark, else the mapping's
  [[noreturn]] void Fail(const std::string& key, const std::string& expectation) const;

  // Each sets *out only when the key is present (defaults stay in place).
  void Number(const std::string& key, double* out);
  void Int(const std::string& key, int* out);
  void Uint64(const std::string& key, std::uint64_t* out);
  void Bool(const std::string& key, bool* out);
  void String(const std::string& key, std::string* out);
  // A string that must be one of `allowed`.
  void Enum(const std::string& key, const std::vector<std::string>& allowed, std::string* out);
  // A number (lo = hi) or a list [lo, hi].
  void RangeOf(const std::string& key, Range* out);
  void IntRangeOf(const std::string& key, long long* lo, long long* hi);
  void StringList(const std::string& key, std::vector<std::string>* out);
  // A mapping name -> number whose names are in `allowed` (absent names get 0).
  void WeightMap(const std::string& key, const std::vector<std::string>& allowed,
                 std::map<std::string, double>* out);
  // A sub-mapping (absent: an empty reader whose accessors keep defaults).
  YamlMap Child(const std::string& key);
  // Keys of the mapping, in file order.
  std::vector<std::string> Keys() const;

  // Throws at the first key never read, and for duplicate keys.
  void Finish() const;

  const std::string& path() const { return path_; }
  const std::string& source() const { return source_; }

 private:
  const YAML::Node* Find(const std::string& key) const;
  double ScalarNumber(const YAML::Node& v, const std::string& path) const;
  long long ScalarInt(const YAML::Node& v, const std::string& path) const;
  [[noreturn]] void FailAt(const YAML::Mark& mark, const std::string& path,
                           const std::string& expectation) const;

  YAML::Node node_;
  std::string path_;
  std::string source_;
  YAML::Mark mark_;
  MarkTable* marks_;
  std::vector<std::pair<std::string, YAML::Node>> entries_;  // key -> value, file order
  std::vector<YAML::Mark> key_marks_;
  mutable std::set<std::string> used_;
};

// Short description of a node's YAML type for error messages ("a list", "'abc'").
std::string Describe(const YAML::Node& node);

}  // namespace cpsim::sim::internal
