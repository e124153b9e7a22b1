// The reference fixtures (tests/data/reference/decode, tests/data/README.md): CenterPose's
// object_pose_decode output for 4 head sets and rep_modes 0, 1, 3, 4, computed
// by the reference implementation itself (PyTorch 1.1 mask semantics).
// Compared: detections with score > 0.05 in top-K order, grid units, before
// soft-NMS and mapping back, every field, to 1e-4.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "pipeline/core/json_io.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/npy_io.h"

namespace cpsim {
namespace {

const std::filesystem::path kRoot = std::filesystem::path(CPSIM_TEST_DATA_DIR) / "reference" / "decode";
constexpr double kTol = 1e-4;

Strategy StrategyOfRepMode(int m) {
  switch (m) {
    case 0:
      return Strategy::kDistance;
    case 1:
      return Strategy::kDispHeatmap;
    case 3:
      return Strategy::kDisplacement;
    case 4:
      return Strategy::kHeatmap;
  }
  return Strategy::kDispHeatmap;
}

// Largest deviation seen over every compared value (printed at the end).
double g_max_error = 0.0;

void Near(double got, double want, const std::string& what) {
  g_max_error = std::max(g_max_error, std::abs(got - want));
  EXPECT_NEAR(got, want, kTol) << what;
}

void ExpectPoints(const Json& expected, const std::array<Vec2, kNumVertices>& got, const std::string& what) {
  ASSERT_EQ(expected.size(), 16u) << what;
  for (size_t j = 0; j < kNumVertices; ++j) {
    Near(got[j].x(), expected[2 * j].get<double>(), what + " vertex " + std::to_string(j) + " x");
    Near(got[j].y(), expected[2 * j + 1].get<double>(), what + " vertex " + std::to_string(j) + " y");
  }
}

// Number of vertices whose point differs from the fixture by more than kTol.
int CountDifferent(const Json& expected, const std::array<Vec2, kNumVertices>& got) {
  int n = 0;
  for (size_t j = 0; j < kNumVertices; ++j) {
    if (std::abs(got[j].x() - expected[2 * j].get<double>()) > kTol ||
        std::abs(got[j].y() - expected[2 * j + 1].get<double>()) > kTol) {
      ++n;
    }
  }
  return n;
}

class FixtureTest : public ::testing::TestWithParam<std::tuple<std::string, int>> {};

TEST_P(FixtureTest, ReproducesReference) {
  const auto [name, rep_mode] = GetParam();
  const auto dir = kRoot / name;
  // The fixture heads are 128x128 grids of the default 512 letterbox; the image
  // size does not matter in grid units.
  const Heads heads = ReadHeadsNpy(dir, LetterboxTransform::CenterPose(512, 512));
  const Json ref = ReadJsonFile(dir / ("expected_rep" + std::to_string(rep_mode) + ".json"));
  ASSERT_EQ(ref.at("rep_mode").get<int>(), rep_mode);
  DecodeOptions o;
  o.strategy = StrategyOfRepMode(rep_mode);
  ASSERT_EQ(RepMode(o.strategy), rep_mode);
  Decoder decoder(o);
  const std::vector<Detection> dets = decoder.DecodeCandidates(heads, 0.05);
  const Json& exp = ref.at("detections");
  ASSERT_EQ(dets.size(), exp.size());
  for (size_t i = 0; i < dets.size(); ++i) {
    const Detection& d = dets[i];
    const Json& e = exp[i];
    const std::string what = name + " rep" + std::to_string(rep_mode) + " det " + std::to_string(i);
    Near(d.score, e.at("score").get<double>(), what + " score");
    const Json& bb = e.at("bboxes");
    Near(d.grid.bbox.x_min, bb[0].get<double>(), what + " bbox");
    Near(d.grid.bbox.y_min, bb[1].get<double>(), what + " bbox");
    Near(d.grid.bbox.x_max, bb[2].get<double>(), what + " bbox");
    Near(d.grid.bbox.y_max, bb[3].get<double>(), what + " bbox");
    ExpectPoints(e.at("kps"), d.grid.kps, what + " kps");
    ExpectPoints(e.at("kps_displacement_mean"), d.grid.kps_displacement_mean,
                 what + " kps_displacement_mean");
    ExpectPoints(e.at("kps_heatmap_mean"), d.grid.kps_heatmap_mean, what + " kps_heatmap_mean");
    const Json& s = e.at("obj_scale");
    for (int k = 0; k < 3; ++k)
      Near(d.obj_scale[k], s[static_cast<size_t>(k)].get<double>(), what + " obj_scale");
  }
  std::printf("max |cpsim - reference| so far: %.3g grid units\n", g_max_error);
}

// The fixtures discriminate: the two rule-7 variants cpsim offers differ from
// the reference on a case built for it (two_separate has a far-shifted peak and
// weak corners), and the PyTorch >= 1.2 defect turns Disp.+Heatmap into
// Displacement (every rule-7 point invalid, the PnP points are the 8
// displacement points of rep_mode 3).
TEST(FixtureVariants, RelativeBoxRuleAndTorchBugDiffer) {
  int total_relative = 0;
  for (const std::string name : {"single_clean", "two_separate", "two_overlap_noise", "border"}) {
    const auto dir = kRoot / name;
    const Heads heads = ReadHeadsNpy(dir, LetterboxTransform::CenterPose(512, 512));
    const Json exp1 = ReadJsonFile(dir / "expected_rep1.json").at("detections");
    const Json exp3 = ReadJsonFile(dir / "expected_rep3.json").at("detections");
    DecodeOptions o;
    o.mean_box_rule = MeanBoxRule::kRelative;
    const auto rel = Decoder(o).DecodeCandidates(heads, 0.05);
    ASSERT_EQ(rel.size(), exp1.size());
    for (size_t i = 0; i < rel.size(); ++i)
      total_relative += CountDifferent(exp1[i].at("kps_heatmap_mean"), rel[i].grid.kps_heatmap_mean);
    DecodeOptions bug;
    bug.emulate_torch_bool_mask_bug = true;
    const auto b = Decoder(bug).DecodeCandidates(heads, 0.05);
    ASSERT_EQ(b.size(), exp3.size());
    for (size_t i = 0; i < b.size(); ++i) {
      for (size_t j = 0; j < kNumVertices; ++j) EXPECT_TRUE(IsInvalidKeypoint(b[i].grid.kps_heatmap_mean[j]));
      ASSERT_EQ(b[i].grid.points.size(), 8u);
      for (size_t j = 0; j < kNumVertices; ++j) {
        EXPECT_NEAR(b[i].grid.points[j].x(), exp3[i].at("kps")[2 * j].get<double>(), kTol);
        EXPECT_NEAR(b[i].grid.points[j].y(), exp3[i].at("kps")[2 * j + 1].get<double>(), kTol);
      }
    }
  }
  std::printf("vertices where the relative box rule differs from the reference: %d\n", total_relative);
  EXPECT_GT(total_relative, 0);
}

INSTANTIATE_TEST_SUITE_P(AllCases, FixtureTest,
                         ::testing::Combine(::testing::Values("single_clean", "two_separate",
                                                              "two_overlap_noise", "border"),
                                            ::testing::Values(0, 1, 3, 4)),
                         [](const auto& info) {
                           return std::get<0>(info.param) + "_rep" + std::to_string(std::get<1>(info.param));
                         });

}  // namespace
}  // namespace cpsim
