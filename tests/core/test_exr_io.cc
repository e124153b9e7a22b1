#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

TEST(ExrIo, FloatAndUintRoundTrip) {
  const auto dir = testing::TestTempDir();
  ExrImage im;
  im.width = 5;
  im.height = 3;
  ExrChannel z{"Z", ExrChannel::Type::kFloat, {}, {}};
  ExrChannel id{"id", ExrChannel::Type::kUint, {}, {}};
  for (int i = 0; i < 15; ++i) {
    z.f.push_back(0.5f + 0.125f * i);
    id.u.push_back(static_cast<std::uint32_t>(i * 1000003u));
  }
  z.f[7] = std::numeric_limits<float>::infinity();  // background depth
  im.channels = {z, id};
  WriteExr(dir / "a.exr", im);
  const ExrImage back = ReadExr(dir / "a.exr");
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 3);
  ASSERT_NE(back.Find("Z"), nullptr);
  ASSERT_NE(back.Find("id"), nullptr);
  EXPECT_EQ(back.Find("Z")->f, z.f);
  EXPECT_EQ(back.Find("id")->u, id.u);
  int w = 0, h = 0;
  EXPECT_EQ(ReadExrFloatChannel(dir / "a.exr", "Z", &w, &h), z.f);
  EXPECT_THROW(ReadExrFloatChannel(dir / "a.exr", "nope", &w, &h), InputError);
}

TEST(ExrIo, CorruptFileIsInputError) {
  const auto dir = testing::TestTempDir();
  std::ofstream(dir / "bad.exr") << "not an exr";
  EXPECT_THROW(ReadExr(dir / "bad.exr"), InputError);
  EXPECT_THROW(ReadExr(dir / "missing.exr"), InputError);
}

}  // namespace
}  // namespace cpsim
