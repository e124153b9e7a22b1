#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "pipeline/heads/synthetic_network.h"
#include "tests/heads/annotation_builder.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeIntrinsics;
using testing::MakeObject;

FrameAnnotation TwoBoxes(int w, int h, long long frame_index = 0) {
  const Intrinsics K = MakeIntrinsics(w, h, 0.9 * std::max(w, h));
  return MakeFrame(K,
                   {MakeObject(K, Vec3(-0.25, 0.05, 1.8), Vec3(0.3, 0.4, 0.3), 20, 25, 1),
                    MakeObject(K, Vec3(0.3, -0.05, 2.2), Vec3(0.4, 0.3, 0.2), -40, 20, 2)},
                   frame_index);
}

TEST(SyntheticPresets, OraclePresetIsTheOracleEncoderBitForBit) {
  const SyntheticNetwork net(SyntheticPreset("oracle"));
  for (const auto& tr :
       {LetterboxTransform::CenterPose(640, 480), LetterboxTransform::Make(640, 480, 512, 384),
        LetterboxTransform::Make(640, 480, 512, 512, ResizeMode::kStretch)}) {
    for (long long fi = 0; fi < 3; ++fi) {
      const FrameAnnotation f = TwoBoxes(640, 480, fi);
      EXPECT_TRUE(net.Run(f, tr) == EncodeOracle(f, tr)) << tr.ToString() << " frame " << fi;
    }
  }
}

TEST(SyntheticPresets, NamesAndErrorSeverityOrder) {
  EXPECT_EQ(SyntheticPresetNames(), (std::vector<std::string>{"oracle", "clean", "typical", "hard"}));
  const auto c = SyntheticPreset("clean"), t = SyntheticPreset("typical"), h = SyntheticPreset("hard");
  // Every error magnitude grows from clean to hard (documented in docs/synthetic-network.md).
  for (auto f : {&SyntheticNetworkOptions::miss_base, &SyntheticNetworkOptions::center_sigma,
                 &SyntheticNetworkOptions::disp_sigma, &SyntheticNetworkOptions::vertex_sigma,
                 &SyntheticNetworkOptions::missing_occluded, &SyntheticNetworkOptions::dims_sigma,
                 &SyntheticNetworkOptions::yaw_flip, &SyntheticNetworkOptions::fp_rate,
                 &SyntheticNetworkOptions::heatmap_noise}) {
    EXPECT_LT(c.*f, t.*f);
    EXPECT_LT(t.*f, h.*f);
  }
  EXPECT_GT(c.score_mean, h.score_mean);
  // The struct's in-class defaults are the typical preset.
  EXPECT_EQ(SyntheticNetworkOptions().ToOverrideString(), t.ToOverrideString());
  try {
    SyntheticPreset("perfect");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("perfect"), std::string::npos);
  }
}

TEST(SyntheticOverrides, ParsesAndRoundTrips) {
  SyntheticNetworkOptions o = SyntheticPreset("oracle");
  ApplySyntheticOverrides(" disp_sigma=0.05, fp_rate = 2 ,seed=42,reference_truncation=true,fill_radius=-1",
                          &o);
  EXPECT_DOUBLE_EQ(o.disp_sigma, 0.05);
  EXPECT_DOUBLE_EQ(o.fp_rate, 2.0);
  EXPECT_EQ(o.seed, 42u);
  EXPECT_TRUE(o.oracle.reference_truncation);
  EXPECT_EQ(o.oracle.fill_radius, -1);
  SyntheticNetworkOptions back = SyntheticPreset("hard");
  ApplySyntheticOverrides(o.ToOverrideString(), &back);
  EXPECT_EQ(back.ToOverrideString(), o.ToOverrideString());
  ApplySyntheticOverrides("", &back);  // empty: nothing changes
  EXPECT_EQ(back.ToOverrideString(), o.ToOverrideString());
  // Every parameter name is accepted.
  for (const auto& name : SyntheticParameterNames()) {
    SyntheticNetworkOptions x;
    const std::string v = name == "reference_truncation" ? "false" : (name == "num_classes" ? "1" : "0.5");
    if (name == "fill_radius" || name == "seed") continue;
    EXPECT_NO_THROW(ApplySyntheticOverrides(name + "=" + v, &x)) << name;
  }
}

TEST(SyntheticOverrides, BadInputNamesTheKey) {
  auto expect_error = [](const std::string& text, const std::string& needle) {
    SyntheticNetworkOptions o;
    const std::string before = o.ToOverrideString();
    try {
      ApplySyntheticOverrides(text, &o, "--synthetic");
      ADD_FAILURE() << "no error for " << text;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
      EXPECT_NE(msg.find("--synthetic"), std::string::npos) << msg;
    }
    EXPECT_EQ(o.ToOverrideString(), before) << "options changed on error";
  };
  expect_error("disp_sigmaa=0.1", "disp_sigmaa");
  expect_error("disp_sigma=abc", "disp_sigma");
  expect_error("disp_sigma=", "disp_sigma");
  expect_error("disp_sigma=0.1x", "disp_sigma");
  expect_error("miss_base=1.5", "miss_base");
  expect_error("score_sigma=nan", "score_sigma");
  expect_error("fp_rate", "fp_rate");
  expect_error("seed=-3", "seed");
  expect_error("fill_radius=2.5", "fill_radius");
  expect_error("reference_truncation=maybe", "reference_truncation");
  expect_error("fp_score_min=0.9,fp_score_max=0.5", "fp_score_max");
  expect_error("disp_sigma=0.1,,fp_rate=1", "empty");
}

TEST(SyntheticDeterminism, SameSeedSameBytesAnyThreadCount) {
  SyntheticNetworkOptions o = SyntheticPreset("hard");
  o.seed = 9;
  const SyntheticNetwork net(o);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const int n = 6;
  std::vector<Heads> seq(n), par(n);
  for (int i = 0; i < n; ++i) seq[static_cast<size_t>(i)] = net.Run(TwoBoxes(640, 480, i), tr);
  ParallelFor(n, 2, [&](long long i) { par[static_cast<size_t>(i)] = net.Run(TwoBoxes(640, 480, i), tr); });
  for (int i = 0; i < n; ++i) EXPECT_TRUE(seq[static_cast<size_t>(i)] == par[static_cast<size_t>(i)]) << i;
  EXPECT_FALSE(seq[0] == seq[1]);  // frames differ
  o.seed = 10;
  EXPECT_FALSE(SyntheticNetwork(o).Run(TwoBoxes(640, 480, 0), tr) == seq[0]);  // seeds differ
}

}  // namespace
}  // namespace cpsim
