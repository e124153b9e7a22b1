#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "pipeline/core/error.h"
#include "pipeline/heads/head_source.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/heads/synthetic_network.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using Kind = HeadSourceSpec::Kind;

TEST(HeadSourceSpec, ParsesEveryForm) {
  EXPECT_EQ(ParseHeadSourceSpec("oracle").kind, Kind::kOracle);
  auto s = ParseHeadSourceSpec("synthetic");
  EXPECT_EQ(s.kind, Kind::kSynthetic);
  EXPECT_EQ(s.preset, "typical");
  EXPECT_EQ(ParseHeadSourceSpec("synthetic:hard").preset, "hard");
  s = ParseHeadSourceSpec("npy:/data/heads:v2");  // only the first colon splits
  EXPECT_EQ(s.kind, Kind::kNpy);
  EXPECT_EQ(s.path, "/data/heads:v2");
  s = ParseHeadSourceSpec("onnx:models/centerpose.onnx");
  EXPECT_EQ(s.kind, Kind::kOnnx);
  EXPECT_EQ(s.ToString(), "onnx:models/centerpose.onnx");
  EXPECT_EQ(ParseHeadSourceSpec("synthetic").ToString(), "synthetic:typical");
}

TEST(HeadSourceSpec, ClearErrors) {
  auto expect = [](const std::string& text, const std::string& needle) {
    try {
      ParseHeadSourceSpec(text, "--heads");
      ADD_FAILURE() << text;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("--heads"), std::string::npos) << msg;
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
    }
  };
  expect("", "oracle, synthetic");
  expect("orcale", "oracle, synthetic");
  expect("oracle:x", "nothing after");
  expect("synthetic:perfect", "perfect");
  expect("synthetic:", "preset");
  expect("npy:", "npy:DIR");
  expect("onnx:", "onnx:MODEL");
  expect("NPY:/x", "oracle, synthetic");
}

TEST(HeadSource, OracleSyntheticAndNpySourcesProduceTheSameHeadsAsTheirModules) {
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  HeadSourceOptions opt;
  HeadRequest req;
  req.annotation = &f;
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads oracle = MakeHeadSource(ParseHeadSourceSpec("oracle"), opt)->Produce(req);
  EXPECT_TRUE(oracle == EncodeOracle(f, tr));
  opt.seed = 5;
  opt.synthetic_overrides = "disp_sigma=0.2";
  const auto syn = MakeHeadSource(ParseHeadSourceSpec("synthetic:clean"), opt);
  SyntheticNetworkOptions so = SyntheticPreset("clean");
  so.seed = 5;
  so.disp_sigma = 0.2;
  EXPECT_TRUE(syn->Produce(req) == SyntheticNetwork(so).Run(f, tr));
  EXPECT_EQ(syn->Info()["parameters"]["disp_sigma"].get<double>(), 0.2);
  // npy: per-frame sub-folders ROOT/<dataset>/<stem>, then ROOT itself.
  const auto root = testing::TestTempDir();
  WriteHeadsNpy(HeadsDumpDir(root, "mugs", 3), oracle);
  const auto npy = MakeHeadSource(ParseHeadSourceSpec("npy:" + root.string()), opt);
  req.dataset = "mugs";
  req.frame_index = 3;
  EXPECT_TRUE(npy->Produce(req) == oracle);
  req.frame_index = 4;
  EXPECT_THROW(npy->Produce(req), InputError);
  EXPECT_FALSE(npy->NeedsImage());
  // Missing annotation, bad options, missing folder.
  EXPECT_THROW(MakeHeadSource(ParseHeadSourceSpec("oracle"), opt)->Produce(HeadRequest{}), InputError);
  opt.input_width = 100;
  EXPECT_THROW(MakeHeadSource(ParseHeadSourceSpec("oracle"), opt), InputError);
  opt.input_width = 512;
  EXPECT_THROW(MakeHeadSource(ParseHeadSourceSpec("npy:/nonexistent/heads"), opt), InputError);
  opt.synthetic_overrides = "bogus=1";
  EXPECT_THROW(MakeHeadSource(ParseHeadSourceSpec("synthetic"), opt), InputError);
}

TEST(HeadSource, OnnxSourceNeedsTheImage) {
  HeadSourceOptions opt;
  const auto src = MakeHeadSource(
      ParseHeadSourceSpec("onnx:" + std::string(CPSIM_SOURCE_DIR) + "/tests/data/onnx/letterbox_probe.onnx"),
      opt);
  EXPECT_TRUE(src->NeedsImage());
  EXPECT_THROW(src->Produce(HeadRequest{}), InputError);
  const cv::Mat img(480, 640, CV_8UC3, cv::Scalar(10, 20, 30));
  HeadRequest req;
  req.image_bgr = &img;
  EXPECT_EQ(src->Produce(req).transform, LetterboxTransform::CenterPose(640, 480));
  EXPECT_THROW(MakeHeadSource(ParseHeadSourceSpec("onnx:/nonexistent.onnx"), opt), InputError);
}

}  // namespace
}  // namespace cpsim
