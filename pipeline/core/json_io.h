// Strict reading of JSON documents with errors that name file and key
// (docs/reliability.md, "Bad input"). Built on nlohmann::json.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

using Json = nlohmann::json;
// Keeps the key order as written: files cpsim writes are stable and readable.
using OrderedJson = nlohmann::ordered_json;

// A position in a JSON document: the file and the key path ("objects[2].dims").
class JsonPath {
 public:
  JsonPath(std::string file, std::string path = "") : file_(std::move(file)), path_(std::move(path)) {}
  JsonPath operator/(const std::string& key) const;
  JsonPath operator[](size_t index) const;
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  // Throws InputError(file, "key '<path>'", expectation).
  [[noreturn]] void Fail(const std::string& expectation) const;

 private:
  std::string file_;
  std::string path_;
};

// Parses a whole file; a missing file, an empty file, a syntax error, a number
// that overflows a double (1e999) or arrays/objects nested more than 100 deep
// (a guard for the recursive code that handles parsed values) throw InputError
// naming the file and the line.
Json ReadJsonFile(const std::filesystem::path& file);
// Parses one line of a JSON-lines file, with the same rules; errors name file and line number.
Json ParseJsonLine(const std::string& text, const std::string& file, long line_number);

// Accessors: each throws InputError at `at / key` when the key is missing or the
// value has the wrong type or is out of range. Numbers must be finite.
const Json& Member(const Json& object, const std::string& key, const JsonPath& at);
bool HasMember(const Json& object, const std::string& key);
// Fails unless every key of `object` is in `allowed`.
void CheckKeys(const Json& object, const std::vector<std::string>& allowed, const JsonPath& at);

double GetNumber(const Json& v, const JsonPath& at);
double GetNumber(const Json& v, const JsonPath& at, double min, double max);
long long GetInt(const Json& v, const JsonPath& at, long long min, long long max);
bool GetBool(const Json& v, const JsonPath& at);
std::string GetString(const Json& v, const JsonPath& at);
Vec2 GetVec2(const Json& v, const JsonPath& at);
Vec3 GetVec3(const Json& v, const JsonPath& at);
// A list of exactly `n` numbers.
std::vector<double> GetNumbers(const Json& v, const JsonPath& at, size_t n);
Keypoints3 GetKeypoints3(const Json& v, const JsonPath& at);
Keypoints2 GetKeypoints2(const Json& v, const JsonPath& at);
Mat4 GetMat4(const Json& v, const JsonPath& at);
// {"quaternion_xyzw": [x, y, z, w], "translation": [x, y, z]}; the quaternion
// must have norm within 1e-3 of 1 (it is then normalised, unless it is unit to
// rounding already, so that ToJson(GetRigid3(x)) is a fixed point: write ->
// read -> write reproduces the bytes).
Rigid3 GetRigid3(const Json& v, const JsonPath& at);

// Writers matching the readers above.
OrderedJson ToJson(const Vec2& v);
OrderedJson ToJson(const Vec3& v);
OrderedJson ToJson(const Keypoints3& kps);
OrderedJson ToJson(const Keypoints2& kps);
OrderedJson ToJson(const Mat4& m);
OrderedJson ToJson(const Rigid3& t);
// The value, or null when there is none (an undefined metric).
OrderedJson ToJson(const std::optional<double>& v);

// Serialises with a fixed format (indent 1, numbers with 17 significant digits
// as nlohmann writes doubles round-trip exactly), newline-terminated.
std::string DumpJson(const OrderedJson& j, int indent = 1);

}  // namespace cpsim
