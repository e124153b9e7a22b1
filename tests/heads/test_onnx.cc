// End-to-end check of the ONNX head source with a probe model
// (tests/data/onnx/make_probe_models.py): pre-processing (letterbox warp, BGR,
// mean/std), output matching and the sigmoid, against values computed by hand.
#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/error.h"
#include "pipeline/heads/onnx_model.h"

namespace cpsim {
namespace {

const std::filesystem::path kModels = std::filesystem::path(CPSIM_SOURCE_DIR) / "tests" / "data" / "onnx";

// The cell of the largest hm value.
cv::Point ArgMax(const Tensor3f& t, int c) {
  cv::Point best(0, 0);
  for (int y = 0; y < t.height(); ++y)
    for (int x = 0; x < t.width(); ++x)
      if (t.at(c, y, x) > t.at(c, best.y, best.x)) best = cv::Point(x, y);
  return best;
}

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

// Normalised values (v/255 - mean) / std, B G R.
const double kWhite = (1 - 0.408) / 0.289 + (1 - 0.447) / 0.274 + (1 - 0.470) / 0.278;
const double kBlack = (0 - 0.408) / 0.289 + (0 - 0.447) / 0.274 + (0 - 0.470) / 0.278;

TEST(Onnx, LetterboxDotLandsOnTheHandComputedCell) {
  OnnxModelOptions o;
  o.model = kModels / "letterbox_probe.onnx";
  OnnxHeadModel model(o);
  EXPECT_TRUE(model.outputs_by_name());
  // 1024x768 landscape image: s = 1024, input x' = 0.5 x, y' = 0.5 (y - 384) + 256 = 0.5 y + 64.
  // A white 8x8 block at x in [80, 87], y in [200, 207] covers input pixels
  // x' in [40, 43], y' in [164, 167] exactly (input pixel i samples image 2i
  // resp. 2(i - 64)): grid cell (10, 41).
  cv::Mat img(768, 1024, CV_8UC3, cv::Scalar(0, 0, 0));
  img(cv::Rect(80, 200, 8, 8)).setTo(cv::Scalar(255, 255, 255));
  // A pure blue (BGR 255, 0, 0) block at x in [400, 407], y in [600, 607]: cell (50, 91).
  img(cv::Rect(400, 600, 8, 8)).setTo(cv::Scalar(255, 0, 0));
  const Heads h = model.Run(img);
  EXPECT_EQ(h.transform, LetterboxTransform::CenterPose(1024, 768));
  EXPECT_EQ(ArgMax(h.hm, 0), cv::Point(10, 41));
  EXPECT_NEAR(h.hm.at(0, 41, 10), Sigmoid(kWhite), 1e-5);
  EXPECT_NEAR(h.hm.at(0, 41, 11), Sigmoid(kBlack), 1e-5);
  EXPECT_NEAR(h.hm.at(0, 5, 5), Sigmoid(kBlack), 1e-5);  // letterbox border (rows < 16) is black
  for (int j = 0; j < 8; ++j) EXPECT_EQ(ArgMax(h.hm_hp, j), cv::Point(10, 41));
  // BGR order and per-channel mean/std: the scale head is the pooled input.
  EXPECT_NEAR(h.scale.at(0, 91, 50), (1 - 0.408) / 0.289, 1e-5);
  EXPECT_NEAR(h.scale.at(1, 91, 50), (0 - 0.447) / 0.274, 1e-5);
  EXPECT_NEAR(h.scale.at(2, 91, 50), (0 - 0.470) / 0.278, 1e-5);
  // Regression heads are raw (no sigmoid).
  EXPECT_FLOAT_EQ(h.wh.at(0, 0, 0), 12.0f);
  EXPECT_FLOAT_EQ(h.reg.at(1, 64, 64), 0.5f);
  EXPECT_FLOAT_EQ(h.hps.at(14, 3, 3), 3.5f);
}

TEST(Onnx, StretchMapping) {
  OnnxModelOptions o;
  o.model = kModels / "letterbox_probe.onnx";
  o.resize = ResizeMode::kStretch;
  OnnxHeadModel model(o);
  // 1024x768 stretched to 512x512: x' = 0.5 x, y' = (2/3) y. Input rows 136..139
  // sample image rows 204, 205.5, 207, 208.5: a white block at y in [203, 210],
  // x in [80, 87] fills grid cell (10, 34), with at most part of a row of
  // neighbouring cells.
  cv::Mat img(768, 1024, CV_8UC3, cv::Scalar(0, 0, 0));
  img(cv::Rect(80, 203, 8, 8)).setTo(cv::Scalar(255, 255, 255));
  const Heads h = model.Run(img);
  EXPECT_EQ(ArgMax(h.hm, 0), cv::Point(10, 34));
  EXPECT_NEAR(h.hm.at(0, 34, 10), Sigmoid(kWhite), 1e-5);
  // Under the letterbox the same block lands elsewhere (0.5 * 203 + 64 = 165.5 -> row 41).
  OnnxModelOptions lb = o;
  lb.resize = ResizeMode::kLetterbox;
  EXPECT_EQ(ArgMax(OnnxHeadModel(lb).Run(img).hm, 0).y, 41);
}

TEST(Onnx, NonSquareInputAndPositionalOutputs) {
  OnnxModelOptions o;
  o.model = kModels / "letterbox_probe_positional.onnx";
  o.input_width = 640;
  o.input_height = 480;
  OnnxHeadModel model(o);
  EXPECT_FALSE(model.outputs_by_name());
  // 1024x768 into 640x480: s = 0.625, x' = 0.625 x, y' = 0.625 y. A white block
  // at x in [128, 133], y in [192, 197] fills input pixels 80..83 (image
  // 128, 129.6, 131.2, 132.8) and rows 120..123 (192 .. 196.8): cell (20, 30).
  cv::Mat img(768, 1024, CV_8UC3, cv::Scalar(0, 0, 0));
  img(cv::Rect(128, 192, 6, 6)).setTo(cv::Scalar(255, 255, 255));
  const Heads h = model.Run(img);
  EXPECT_EQ(h.grid_width(), 160);
  EXPECT_EQ(h.grid_height(), 120);
  EXPECT_EQ(ArgMax(h.hm, 0), cv::Point(20, 30));
  EXPECT_NEAR(h.hm.at(0, 30, 20), Sigmoid(kWhite), 1e-5);
  EXPECT_FLOAT_EQ(h.wh.at(1, 7, 7), 20.0f);  // by position: out1 is wh
}

TEST(Onnx, ErrorsNameTheModel) {
  OnnxModelOptions o;
  o.model = kModels / "missing.onnx";
  try {
    OnnxHeadModel m(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.onnx"), std::string::npos);
  }
  o.model = kModels / "make_probe_models.py";  // not a model
  EXPECT_THROW(OnnxHeadModel m(o), InputError);
  o.model = kModels / "letterbox_probe.onnx";
  o.input_width = 500;
  EXPECT_THROW(OnnxHeadModel m(o), InputError);
  o.input_width = 512;
  OnnxHeadModel m(o);
  EXPECT_THROW(m.Run(cv::Mat(10, 10, CV_8UC1)), InputError);
}

}  // namespace
}  // namespace cpsim
