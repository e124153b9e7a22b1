#include "pipeline/core/json_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"

namespace cpsim {

JsonPath JsonPath::operator/(const std::string& key) const {
  return JsonPath(file_, path_.empty() ? key : path_ + "." + key);
}

JsonPath JsonPath::operator[](size_t index) const {
  return JsonPath(file_, path_ + "[" + std::to_string(index) + "]");
}

void JsonPath::Fail(const std::string& expectation) const {
  throw InputError(file_, path_.empty() ? std::string() : "key '" + path_ + "'", "expected " + expectation);
}

namespace {
std::string TypeName(const Json& v) {
  if (v.is_number() || v.is_boolean() || v.is_string()) {
    std::string s = v.dump();
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return std::string(v.type_name()) + " " + s;
  }
  return v.type_name();
}

// 1-based line of a byte offset in text.
long LineOfOffset(const std::string& text, size_t offset) {
  offset = std::min(offset, text.size());
  return 1 + static_cast<long>(std::count(text.begin(), text.begin() + static_cast<long>(offset), '\n'));
}

// Normalises a quaternion unless it is already unit to within rounding. Plain
// normalized() is not idempotent in floating point (normalising its result can
// change the last bit), so a write -> read -> write cycle would not reproduce
// the bytes; a quaternion that is unit to 4e-15 is kept as it is.
Eigen::Quaterniond StableNormalized(const Eigen::Quaterniond& q) {
  return std::abs(q.squaredNorm() - 1.0) <= 4e-15 ? q : q.normalized();
}

// Deepest nesting of arrays/objects accepted. No cpsim format nests more than a
// few levels; the limit keeps recursive code (nlohmann's dump, copies) from
// overflowing the stack on hostile input.
constexpr int kMaxJsonDepth = 100;

// Byte offset where `text` first nests deeper than kMaxJsonDepth (brackets
// outside strings), or npos.
size_t TooDeepAt(const std::string& text) {
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth) return i;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return std::string::npos;
}

// Parses `text`; every failure is an InputError naming `file` and a line.
// `line_of` maps a byte offset to the line reported; `what_expected` prefixes the reason.
Json ParseChecked(const std::string& text, const std::string& file,
                  const std::function<long(size_t)>& line_of, const std::string& what_expected) {
  const size_t deep = TooDeepAt(text);
  if (deep != std::string::npos) {
    throw InputError(
        file, std::to_string(line_of(deep)),
        what_expected + " (arrays and objects nested at most " + std::to_string(kMaxJsonDepth) + " deep)");
  }
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    throw InputError(file, std::to_string(line_of(e.byte == 0 ? 0 : e.byte - 1)),
                     what_expected + " (" + (pos == std::string::npos ? what : what.substr(pos)) + ")");
  } catch (const Json::exception& e) {
    // For example out_of_range.406 "number overflow parsing '1e999'": no byte
    // offset is given, so locate the quoted token if possible.
    std::string what = e.what();
    size_t offset = 0;
    const auto q1 = what.find('\'');
    const auto q2 = q1 == std::string::npos ? std::string::npos : what.find('\'', q1 + 1);
    if (q2 != std::string::npos) {
      const auto at = text.find(what.substr(q1 + 1, q2 - q1 - 1));
      if (at != std::string::npos) offset = at;
    }
    const auto bracket = what.find("] ");
    throw InputError(
        file, std::to_string(line_of(offset)),
        what_expected + " (" + (bracket == std::string::npos ? what : what.substr(bracket + 2)) + ")");
  }
}
}  // namespace

Json ReadJsonFile(const std::filesystem::path& file) {
  const std::string text = ReadFileBytes(file, kMaxJsonBytes, "a readable JSON file");
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) {
    throw InputError(file.string(), "", "a JSON document, got an empty file");
  }
  return ParseChecked(
      text, file.string(), [&](size_t offset) { return LineOfOffset(text, offset); }, "valid JSON");
}

Json ParseJsonLine(const std::string& text, const std::string& file, long line_number) {
  return ParseChecked(
      text, file, [&](size_t) { return line_number; }, "one valid JSON value per line");
}

const Json& Member(const Json& object, const std::string& key, const JsonPath& at) {
  if (!object.is_object()) at.Fail("an object, got " + TypeName(object));
  const auto it = object.find(key);
  if (it == object.end()) (at / key).Fail("this key to be present");
  return *it;
}

bool HasMember(const Json& object, const std::string& key) {
  return object.is_object() && object.contains(key);
}

void CheckKeys(const Json& object, const std::vector<std::string>& allowed, const JsonPath& at) {
  if (!object.is_object()) at.Fail("an object, got " + TypeName(object));
  for (const auto& [key, value] : object.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      (at / key).Fail("one of the known keys (" + list + "); unknown key");
    }
  }
}

double GetNumber(const Json& v, const JsonPath& at) {
  if (!v.is_number()) at.Fail("a number, got " + TypeName(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) at.Fail("a finite number");
  return x;
}

double GetNumber(const Json& v, const JsonPath& at, double min, double max) {
  const double x = GetNumber(v, at);
  if (x < min || x > max) {
    std::ostringstream os;
    os.precision(9);
    os << "a number in [" << min << ", " << max << "], got " << x;
    at.Fail(os.str());
  }
  return x;
}

long long GetInt(const Json& v, const JsonPath& at, long long min, long long max) {
  if (!v.is_number_integer()) {
    if (v.is_number_float()) {
      const double d = v.get<double>();
      if (!(std::isfinite(d) && d == std::floor(d) && std::abs(d) < 9e15))
        at.Fail("an integer, got " + TypeName(v));
      const auto x = static_cast<long long>(d);
      if (x < min || x > max)
        at.Fail("an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                std::to_string(x));
      return x;
    }
    at.Fail("an integer, got " + TypeName(v));
  }
  long long x = 0;
  if (v.is_number_unsigned()) {
    const auto u = v.get<unsigned long long>();
    if (u > static_cast<unsigned long long>(max))
      at.Fail("an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
              std::to_string(u));
    x = static_cast<long long>(u);
  } else {
    x = v.get<long long>();
  }
  if (x < min || x > max)
    at.Fail("an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
            std::to_string(x));
  return x;
}

bool GetBool(const Json& v, const JsonPath& at) {
  if (!v.is_boolean()) at.Fail("true or false, got " + TypeName(v));
  return v.get<bool>();
}

std::string GetString(const Json& v, const JsonPath& at) {
  if (!v.is_string()) at.Fail("a string, got " + TypeName(v));
  return v.get<std::string>();
}

std::vector<double> GetNumbers(const Json& v, const JsonPath& at, size_t n) {
  if (!v.is_array() || v.size() != n) {
    at.Fail("a list of " + std::to_string(n) + " numbers, got " +
            (v.is_array() ? "a list of " + std::to_string(v.size()) : TypeName(v)));
  }
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = GetNumber(v[i], at[i]);
  return out;
}

Vec2 GetVec2(const Json& v, const JsonPath& at) {
  const auto x = GetNumbers(v, at, 2);
  return {x[0], x[1]};
}

Vec3 GetVec3(const Json& v, const JsonPath& at) {
  const auto x = GetNumbers(v, at, 3);
  return {x[0], x[1], x[2]};
}

Keypoints3 GetKeypoints3(const Json& v, const JsonPath& at) {
  if (!v.is_array() || v.size() != kNumKeypoints) {
    at.Fail("9 keypoints as a 9x3 list, got " +
            (v.is_array() ? std::to_string(v.size()) + " rows" : TypeName(v)));
  }
  Keypoints3 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = GetVec3(v[i], at[i]);
  return out;
}

Keypoints2 GetKeypoints2(const Json& v, const JsonPath& at) {
  if (!v.is_array() || v.size() != kNumKeypoints) {
    at.Fail("9 keypoints as a 9x2 list, got " +
            (v.is_array() ? std::to_string(v.size()) + " rows" : TypeName(v)));
  }
  Keypoints2 out;
  for (int i = 0; i < kNumKeypoints; ++i) out[i] = GetVec2(v[i], at[i]);
  return out;
}

Mat4 GetMat4(const Json& v, const JsonPath& at) {
  if (!v.is_array() || v.size() != 4) at.Fail("a 4x4 matrix as a list of 4 rows");
  Mat4 m;
  for (int r = 0; r < 4; ++r) {
    const auto row = GetNumbers(v[r], at[r], 4);
    for (int c = 0; c < 4; ++c) m(r, c) = row[c];
  }
  return m;
}

Rigid3 GetRigid3(const Json& v, const JsonPath& at) {
  CheckKeys(v, {"quaternion_xyzw", "translation"}, at);
  const auto q = GetNumbers(Member(v, "quaternion_xyzw", at), at / "quaternion_xyzw", 4);
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (std::abs(quat.norm() - 1.0) > 1e-3) (at / "quaternion_xyzw").Fail("a unit quaternion [x, y, z, w]");
  const Vec3 t = GetVec3(Member(v, "translation", at), at / "translation");
  Rigid3 out;  // (not the constructor: it normalises again)
  out.rotation = StableNormalized(quat);
  out.translation = t;
  return out;
}

OrderedJson ToJson(const Vec2& v) { return OrderedJson::array({v.x(), v.y()}); }
OrderedJson ToJson(const Vec3& v) { return OrderedJson::array({v.x(), v.y(), v.z()}); }

OrderedJson ToJson(const Keypoints3& kps) {
  OrderedJson a = OrderedJson::array();
  for (const auto& p : kps) a.push_back(ToJson(p));
  return a;
}

OrderedJson ToJson(const Keypoints2& kps) {
  OrderedJson a = OrderedJson::array();
  for (const auto& p : kps) a.push_back(ToJson(p));
  return a;
}

OrderedJson ToJson(const Mat4& m) {
  OrderedJson a = OrderedJson::array();
  for (int r = 0; r < 4; ++r) a.push_back(OrderedJson::array({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
  return a;
}

OrderedJson ToJson(const std::optional<double>& v) { return v ? OrderedJson(*v) : OrderedJson(nullptr); }

OrderedJson ToJson(const Rigid3& t) {
  Eigen::Quaterniond q = StableNormalized(t.rotation);
  if (q.w() < 0) q.coeffs() *= -1.0;  // canonical sign: w >= 0
  OrderedJson j;
  j["quaternion_xyzw"] = OrderedJson::array({q.x(), q.y(), q.z(), q.w()});
  j["translation"] = ToJson(t.translation);
  return j;
}

std::string DumpJson(const OrderedJson& j, int indent) {
  // NaN/Inf would be written as null; writers must never produce them.
  return j.dump(indent) + "\n";
}

}  // namespace cpsim
