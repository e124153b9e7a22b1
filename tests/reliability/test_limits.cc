// Limits (docs/reliability.md, item 7): requests that would exhaust memory or
// run for ever are refused up front with one clear line (exit 2), checked here
// under an address-space limit (RLIMIT_AS = 1 GiB) so that a regression that
// tries the allocation fails the test instead of swapping the machine. (Skipped
// under AddressSanitizer, which reserves terabytes of virtual memory; the cases
// still run unlimited there.)
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/reliability/fixture.h"

#if defined(__SANITIZE_ADDRESS__)
#define CPSIM_RELIABILITY_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CPSIM_RELIABILITY_ASAN 1
#endif
#endif

namespace cpsim::reliability {
namespace {

#ifdef CPSIM_RELIABILITY_ASAN
constexpr long long kAddressSpaceLimit = 0;
#else
constexpr long long kAddressSpaceLimit = 1LL << 30;
#endif

struct LimitCase {
  std::string name;
  std::function<void(const fs::path&)> prepare;
  std::vector<std::string> args;
  std::vector<std::string> mentions;
};

void RunLimitCases(const std::vector<LimitCase>& cases) {
  const Fixture& fx = GetFixture();
  const fs::path base =
      fs::temp_directory_path() / "cpsim_tests" / ("reliability_limits." + std::to_string(::getpid()));
  fs::remove_all(base);
  for (const LimitCase& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path dir = base / c.name;
    fs::create_directories(dir);
    fs::copy_file(fx.scene(), dir / "tiny.yaml");
    CopyTree(fx.ds(), dir / "ds");
    CopyTree(fx.heads(), dir / "heads");
    c.prepare(dir);
    ChildSpec spec;
    spec.args = c.args;
    spec.cwd = dir;
    spec.address_space_limit = kAddressSpaceLimit;
    spec.timeout_s = 20;  // refusing is immediate; a hang is a failure
    const ChildOutput o = RunCpsim(spec);
    EXPECT_EQ(o.exit_code, 2) << o.Describe();
    EXPECT_EQ(CountLines(o.err), 1u) << o.Describe();
    EXPECT_EQ(o.err.find("out of memory"), std::string::npos) << "refused only after trying: " << o.err;
    for (const auto& m : c.mentions) EXPECT_NE(o.err.find(m), std::string::npos) << m << " not in: " << o.err;
    EXPECT_LT(o.seconds, 10.0) << "took " << o.seconds << " s to refuse";
    EXPECT_FALSE(fs::exists(dir / "out"));
  }
}

void Nothing(const fs::path&) {}

TEST(Limits, AbsurdRequestsAreRefusedUpFront) {
  auto scene = [](const std::string& text) {
    return [text](const fs::path& d) { WriteText(d / "s.yaml", text); };
  };
  const std::vector<std::string> render = {"render", "--scene", "s.yaml", "--frames", "1", "--out", "out"};
  const std::vector<LimitCase> cases = {
      {"scene_100k_targets",
       scene("version: 1\ncategory: mug\ntargets: {count: 100000}\n"),
       render,
       {"targets.count"}},
      {"scene_100k_distractors",
       scene("version: 1\ncategory: mug\ndistractors: {count: [0, 100000]}\n"),
       render,
       {"distractors.count"}},
      {"scene_100k_lights",
       scene("version: 1\ncategory: mug\nlights: {count: 100000}\n"),
       render,
       {"lights.count"}},
      {"scene_image_100k_by_100k",
       scene("version: 1\ncategory: mug\nimage: {width: 100000, height: 100000}\n"),
       render,
       {"image.width"}},
      {"scene_image_16k_by_16k",
       scene("version: 1\ncategory: mug\nimage: {width: 16384, height: 16384}\n"),
       render,
       {"image"}},
      {"scene_samples_1e9",
       scene("version: 1\ncategory: mug\nrender: {samples_per_pixel: 1000000000}\n"),
       render,
       {"render.samples_per_pixel"}},
      {"scene_sequence_1e9",
       scene("version: 1\ncategory: mug\ncamera: {mode: sequence, sequence: {frames: 1000000000}}\n"),
       render,
       {"camera.sequence.frames"}},
      {"frames_1e12",
       Nothing,
       {"render", "--scene", "tiny.yaml", "--frames", "1000000000000", "--out", "out"},
       {"--frames"}},
      {"run_frames_1e12", Nothing, {"run", "--out", "out", "--frames", "1000000000000"}, {"--frames"}},
      {"npy_huge_shape",
       [](const fs::path& d) {
         // A header declaring 10^15 elements and no data.
         std::string npy = NpyBytes(1, 1, 1, {0.0f});
         npy = npy.substr(0, npy.size() - 4);
         const auto at = npy.find("(1, 1, 1)");
         npy.replace(at, 9, "(100000, 100000, 100000)");
         WriteText(d / "heads/tiny/000000/hm.npy", npy);
       },
       {"infer", "--data", "ds", "--heads", "npy:heads", "--out", "out"},
       {"heads/tiny/000000/hm.npy", "shape"}},
      {"npy_large_shape_truncated",
       [](const fs::path& d) {
         // A plausible-looking (1, 40000, 40000) header (6.4 GB of floats) with 4 bytes of data.
         std::string npy = NpyBytes(1, 1, 1, {0.0f});
         const auto at = npy.find("(1, 1, 1)");
         npy.replace(at, 9, "(1, 40000, 40000)");
         WriteText(d / "heads/tiny/000000/hm.npy", npy);
       },
       {"infer", "--data", "ds", "--heads", "npy:heads", "--out", "out"},
       {"heads/tiny/000000/hm.npy", "truncated"}},
      {"annotation_absurd_dims",
       [](const fs::path& d) {
         EditJson(d / "ds/frames/000001.json", [](OJson& j) {
           j["objects"][0]["dims"] = {1e300, 1e300, 1e300};
         });
       },
       {"infer", "--data", "ds", "--heads", "oracle", "--out", "out"},
       {"ds/frames/000001.json", "objects[0].dims"}},
      {"annotation_huge_image",
       [](const fs::path& d) {
         EditJson(d / "ds/frames/000001.json", [](OJson& j) {
           j["image"]["width"] = 16384;
           j["image"]["height"] = 16384;
         });
       },
       {"infer", "--data", "ds", "--heads", "oracle", "--out", "out"},
       {"ds/frames/000001.json", "image"}},
      {"manifest_1e8_frames",
       [](const fs::path& d) {
         EditJson(d / "ds/manifest.json", [](OJson& j) { j["frame_count"] = 100000000; });
       },
       {"infer", "--data", "ds", "--heads", "oracle", "--out", "out"},
       {"frame 3 is missing"}},
      {"merge_manifest_1e8_frames",
       [](const fs::path& d) {
         EditJson(d / "ds/manifest.json", [](OJson& j) { j["frame_count"] = 100000000; });
       },
       {"merge", "ds", "--out", "out"},
       {"frame 3"}},
      {"input_size_huge",
       Nothing,
       {"infer", "--data", "ds", "--heads", "oracle", "--input-size", "65536", "--out", "out"},
       {"input_width"}},
      {"symmetric_rotations_huge",
       Nothing,
       {"eval", "--data", "ds", "--pred", "ds", "--out", "out", "--symmetric-rotations", "1000000000"},
       {"--symmetric-rotations"}},
      {"k_huge",
       Nothing,
       {"infer", "--data", "ds", "--heads", "oracle", "--k", "1000000000", "--out", "out"},
       {"--k"}},
  };
  RunLimitCases(cases);
}

}  // namespace
}  // namespace cpsim::reliability
