#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/error.h"
#include "pipeline/core/json_io.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonIo, ErrorsNameFileAndKey) {
  const Json j = Json::parse(R"({"a": {"b": [1, 2, "x"]}, "n": null, "i": 2.5})");
  const JsonPath at("f.json");
  const std::string e1 = ErrorOf([&] { GetVec3(Member(Member(j, "a", at), "b", at / "a"), at / "a" / "b"); });
  EXPECT_EQ(e1, "f.json:key 'a.b[2]': expected a number, got string \"x\"");
  const std::string e2 = ErrorOf([&] { Member(j, "missing", at); });
  EXPECT_EQ(e2, "f.json:key 'missing': expected this key to be present");
  // NaN is written as null by JSON writers; it must not pass as a number.
  const std::string e3 = ErrorOf([&] { GetNumber(Member(j, "n", at), at / "n"); });
  EXPECT_NE(e3.find("expected a number"), std::string::npos);
  const std::string e4 = ErrorOf([&] { GetInt(Member(j, "i", at), at / "i", 0, 10); });
  EXPECT_NE(e4.find("expected an integer"), std::string::npos);
  const std::string e5 = ErrorOf([&] { CheckKeys(j, {"a", "n"}, at); });
  EXPECT_NE(e5.find("key 'i'"), std::string::npos);
}

TEST(JsonIo, RangeChecks) {
  const JsonPath at("f.json");
  EXPECT_DOUBLE_EQ(GetNumber(Json(0.5), at, 0.0, 1.0), 0.5);
  EXPECT_THROW(GetNumber(Json(1.5), at, 0.0, 1.0), InputError);
  EXPECT_THROW(GetInt(Json(-1), at, 0, 10), InputError);
  EXPECT_EQ(GetInt(Json(3.0), at, 0, 10), 3);
}

TEST(JsonIo, SyntaxErrorNamesLine) {
  const auto dir = testing::TestTempDir();
  const auto file = dir / "bad.json";
  std::ofstream(file) << "{\n  \"a\": 1,\n  \"b\": ]\n}\n";
  const std::string e = ErrorOf([&] { ReadJsonFile(file); });
  EXPECT_NE(e.find("bad.json:3:"), std::string::npos) << e;
  std::ofstream(dir / "empty.json") << "";
  EXPECT_NE(ErrorOf([&] { ReadJsonFile(dir / "empty.json"); }).find("empty file"), std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ReadJsonFile(dir / "missing.json");
            }).find("missing.json: a readable JSON file (no such file)"),
            std::string::npos);
}

TEST(JsonIo, Rigid3RoundTrip) {
  const Rigid3 t(AxisAngle(Vec3(1, -2, 0.5), 2.5), Vec3(0.25, -1.5, 3.0));
  const OrderedJson j = ToJson(t);
  const Rigid3 back = GetRigid3(Json::parse(j.dump()), JsonPath("x"));
  EXPECT_TRUE(testing::PosesNear(back, t, 1e-15, 0.0));
  // Non-unit quaternions are rejected.
  EXPECT_THROW(
      GetRigid3(Json::parse(R"({"quaternion_xyzw":[0,0,0,2],"translation":[0,0,0]})"), JsonPath("x")),
      InputError);
}

TEST(JsonIo, DoublesRoundTripExactly) {
  const double values[] = {0.1, 1.0 / 3.0, 663.03, 1e-300, -123456.789012345678};
  for (double v : values) {
    const std::string s = DumpJson(OrderedJson(v));
    EXPECT_EQ(Json::parse(s).get<double>(), v) << s;
  }
}

}  // namespace
}  // namespace cpsim
