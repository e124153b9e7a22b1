#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/heads/oracle.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

namespace fs = std::filesystem;
const fs::path kRef = fs::path(CPSIM_TEST_DATA_DIR) / "reference" / "decode";

// Expects an InputError whose message contains every needle.
template <typename F>
void ExpectInputError(F&& f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos);
    for (const auto& n : needles)
      EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

std::string Header(const std::string& dict, int major = 1) {
  std::string h = dict;
  const size_t pre = major == 1 ? 10 : 12;
  const size_t total = pre + h.size() + 1;
  h.append((total + 63) / 64 * 64 - total, ' ');
  h.push_back('\n');
  std::string out("\x93NUMPY", 6);
  out.push_back(static_cast<char>(major));
  out.push_back('\0');
  if (major == 1) {
    out.push_back(static_cast<char>(h.size() & 0xff));
    out.push_back(static_cast<char>(h.size() >> 8));
  } else {
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((h.size() >> (8 * k)) & 0xff));
  }
  return out + h;
}

std::string Floats(std::initializer_list<float> v) {
  std::string s(v.size() * 4, '\0');
  size_t k = 0;
  for (float f : v) std::memcpy(&s[4 * k++], &f, 4);  // the test machine is little-endian (x86-64)
  return s;
}

TEST(Npy, ReadsNumpyFilesAndRewritesThemByteForByte) {
  // The reference files were written by numpy.save: decoding then encoding
  // must reproduce the same bytes (header layout and padding included).
  for (const char* c : {"single_clean", "border"}) {
    for (const char* head : {"hm", "hps", "scale"}) {
      const fs::path f = kRef / c / (std::string(head) + ".npy");
      const std::string bytes = ReadFileBytes(f);
      const Tensor3f t = DecodeNpy(bytes, f.string());
      EXPECT_EQ(t.height(), 128);
      EXPECT_EQ(t.width(), 128);
      EXPECT_EQ(EncodeNpy(t), bytes) << f;
    }
  }
  // Known values: single_clean's hm peaks at 0.95 (its top detection score).
  const Tensor3f hm = ReadNpy(kRef / "single_clean" / "hm.npy");
  float mx = 0;
  for (size_t k = 0; k < hm.size(); ++k) mx = std::max(mx, hm.data()[k]);
  EXPECT_FLOAT_EQ(mx, 0.95f);
}

TEST(Npy, Version2AndDoubleQuotes) {
  const std::string b = Header("{\"descr\": \"<f4\", \"shape\": (1, 1, 2), \"fortran_order\": False}", 2) +
                        Floats({1.5f, -2.0f});
  const Tensor3f t = DecodeNpy(b, "v2.npy");
  EXPECT_EQ(t.ShapeString(), "(1, 1, 2)");
  EXPECT_EQ(t.at(0, 0, 1), -2.0f);
}

TEST(Npy, RoundTripThroughFile) {
  const fs::path dir = testing::TestTempDir();
  Tensor3f t(2, 3, 4);
  for (size_t k = 0; k < t.size(); ++k) t.data()[k] = static_cast<float>(k) * 0.25f - 1.0f;
  WriteNpy(dir / "a.npy", t);
  EXPECT_EQ(ReadNpy(dir / "a.npy"), t);
}

TEST(Npy, MalformedFilesAreInputErrors) {
  const std::string ok = "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1, 2), }";
  const std::string data = Floats({1.0f, 2.0f});
  EXPECT_NO_THROW(DecodeNpy(Header(ok) + data, "f.npy"));
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 1, 1), }") + data, "f.npy");
      },
      {"f.npy", "<f4", "<f8"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '>f4', 'fortran_order': False, 'shape': (1, 1, 2), }") + data, "f.npy");
      },
      {"f.npy", "<f4"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '<f4', 'fortran_order': True, 'shape': (1, 1, 2), }") + data, "f.npy");
      },
      {"f.npy", "Fortran"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 2), }") + data, "f.npy");
      },
      {"f.npy", "3-D", "(1, 2)"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1, 1, 2), }") + data,
                  "f.npy");
      },
      {"f.npy", "3-D"});
  ExpectInputError([&] { DecodeNpy(Header(ok) + data.substr(0, 5), "f.npy"); }, {"f.npy", "truncated"});
  ExpectInputError([&] { DecodeNpy(Header(ok) + data + "xx", "f.npy"); }, {"f.npy", "trailing"});
  ExpectInputError([&] { DecodeNpy(Header(ok).substr(0, 30), "f.npy"); }, {"f.npy", "truncated"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header(ok) + Floats({1.0f, std::numeric_limits<float>::quiet_NaN()}), "f.npy");
      },
      {"f.npy", "NaN", "(0, 0, 1)"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header(ok) + Floats({std::numeric_limits<float>::infinity(), 1.0f}), "f.npy");
      },
      {"f.npy", "Inf"});
  ExpectInputError([&] { DecodeNpy("PK\x03\x04 not numpy", "f.npy"); }, {"f.npy", "magic"});
  std::string v3 = Header(ok) + data;
  v3[6] = 3;
  ExpectInputError([&] { DecodeNpy(v3, "f.npy"); }, {"f.npy", "version"});
  ExpectInputError([&] { DecodeNpy(Header("{'descr': '<f4', 'shape': (1, 1, 2), }") + data, "f.npy"); },
                   {"f.npy", "fortran_order"});
  ExpectInputError(
      [&] {
        DecodeNpy(Header("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 1, 2), 'x': 1}") + data,
                  "f.npy");
      },
      {"f.npy", "'x'"});
  ExpectInputError([&] { ReadNpy("/nonexistent/hm.npy"); }, {"/nonexistent/hm.npy"});
}

Heads OracleHeads() {
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  return EncodeOracle(f, LetterboxTransform::CenterPose(640, 480));
}

TEST(HeadsNpy, DumpAndLoadAreIdentical) {
  const fs::path dir = testing::TestTempDir() / "frame";
  const Heads h = OracleHeads();
  WriteHeadsNpy(dir, h);
  for (const char* n : kHeadNames) EXPECT_TRUE(fs::exists(dir / (std::string(n) + ".npy"))) << n;
  const Heads back = ReadHeadsNpy(dir, std::nullopt);  // transform.json was written
  EXPECT_TRUE(back == h);
  EXPECT_EQ(back.transform, h.transform);
}

TEST(HeadsNpy, TransformFallbackAndMissingFiles) {
  const fs::path dir = testing::TestTempDir() / "frame";
  const Heads h = OracleHeads();
  WriteHeadsNpy(dir, h);
  fs::remove(dir / "transform.json");
  ExpectInputError([&] { ReadHeadsNpy(dir, std::nullopt); }, {"transform.json"});
  EXPECT_EQ(ReadHeadsNpy(dir, LetterboxTransform::CenterPose(640, 480)).transform, h.transform);
  fs::remove(dir / "hp_offset.npy");
  ExpectInputError([&] { ReadHeadsNpy(dir, LetterboxTransform::CenterPose(640, 480)); }, {"hp_offset.npy"});
  ExpectInputError([&] { ReadHeadsNpy(dir / "nope", std::nullopt); }, {"nope"});
}

TEST(HeadsNpy, WrongChannelsRangeAndGridAreInputErrorsNamingTheFile) {
  const fs::path dir = testing::TestTempDir() / "frame";
  const Heads h = OracleHeads();
  WriteHeadsNpy(dir, h);
  WriteNpy(dir / "hps.npy", Tensor3f(15, 128, 128));
  ExpectInputError([&] { ReadHeadsNpy(dir, std::nullopt); }, {"hps.npy", "16 channels"});
  WriteNpy(dir / "hps.npy", h.hps);
  Tensor3f hot = h.hm_hp;
  hot.at(3, 10, 20) = 1.5f;  // logits instead of probabilities
  WriteNpy(dir / "hm_hp.npy", hot);
  ExpectInputError([&] { ReadHeadsNpy(dir, std::nullopt); }, {"hm_hp.npy", "[0, 1]", "c=3, y=10, x=20"});
  WriteNpy(dir / "hm_hp.npy", h.hm_hp);
  WriteNpy(dir / "scale.npy", Tensor3f(3, 96, 128));
  ExpectInputError([&] { ReadHeadsNpy(dir, std::nullopt); }, {dir.string(), "scale", "128x128"});
}

}  // namespace
}  // namespace cpsim
