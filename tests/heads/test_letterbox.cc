#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"
#include "pipeline/core/random.h"
#include "pipeline/heads/letterbox.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::VecNear;

TEST(Letterbox, CenterPoseFormulaLandscape) {
  // 640x480 into 512: s = max(W, H) = 640, x' = (512/640)(x - 320) + 256.
  const auto t = LetterboxTransform::CenterPose(640, 480);
  EXPECT_EQ(t.grid_width(), 128);
  EXPECT_EQ(t.grid_height(), 128);
  EXPECT_DOUBLE_EQ(t.scale_x(), 0.8);
  EXPECT_DOUBLE_EQ(t.scale_y(), 0.8);
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(0, 0)), Vec2(0, 64), 1e-12));
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(320, 240)), Vec2(256, 256), 1e-12));
  EXPECT_TRUE(VecNear(t.ImageToGrid(Vec2(320, 240)), Vec2(64, 64), 1e-12));
  EXPECT_TRUE(VecNear(t.ImageToGrid(Vec2(100, 50)), Vec2(20, 26), 1e-12));  // (0.8*(100-320)+256)/4
  // docs/reference.md#letterbox inverse for the grid: x = c_x + (x' - 64) s / 128.
  Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    const Vec2 g(rng.Uniform(-10, 140), rng.Uniform(-10, 140));
    const Vec2 expect(320 + (g.x() - 64) * 640 / 128, 240 + (g.y() - 64) * 640 / 128);
    EXPECT_TRUE(VecNear(t.GridToImage(g), expect, 1e-9));
  }
}

TEST(Letterbox, CenterPoseFormulaPortraitObjectron) {
  // 600x800 portrait Objectron frame: s = 800, scale 0.64.
  const auto t = LetterboxTransform::CenterPose(600, 800);
  EXPECT_DOUBLE_EQ(t.scale_x(), 0.64);
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(300, 400)), Vec2(256, 256), 1e-12));
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(0, 0)), Vec2(256 - 0.64 * 300, 0), 1e-12));
}

TEST(Letterbox, StretchUsesIndependentScales) {
  const auto t = LetterboxTransform::Make(640, 480, 512, 512, ResizeMode::kStretch);
  EXPECT_DOUBLE_EQ(t.scale_x(), 0.8);
  EXPECT_DOUBLE_EQ(t.scale_y(), 512.0 / 480.0);
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(0, 0)), Vec2(0, 0), 1e-12));
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(640, 480)), Vec2(512, 512), 1e-12));
}

TEST(Letterbox, NonSquareInput) {
  // 1280x720 into 640x384: s = min(0.5, 0.5333) = 0.5, grid 160x96.
  const auto t = LetterboxTransform::Make(1280, 720, 640, 384);
  EXPECT_EQ(t.grid_width(), 160);
  EXPECT_EQ(t.grid_height(), 96);
  EXPECT_DOUBLE_EQ(t.scale_y(), 0.5);
  // Vertical border of (384 - 360) / 2 = 12 input pixels.
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(0, 0)), Vec2(0, 12), 1e-12));
}

TEST(Letterbox, RoundTripsAndMatricesAgree) {
  for (const auto& t : {LetterboxTransform::CenterPose(640, 480), LetterboxTransform::CenterPose(480, 640),
                        LetterboxTransform::Make(800, 600, 384, 512, ResizeMode::kStretch),
                        LetterboxTransform::Make(1280, 720, 640, 384)}) {
    const cv::Mat m = t.ImageToGridMatrix(), mi = t.GridToImageMatrix(), mn = t.ImageToInputMatrix();
    Rng rng(2);
    for (int i = 0; i < 50; ++i) {
      const Vec2 p(rng.Uniform(-50, 1300), rng.Uniform(-50, 800));
      EXPECT_TRUE(VecNear(t.GridToImage(t.ImageToGrid(p)), p, 1e-9)) << t.ToString();
      EXPECT_TRUE(VecNear(t.InputToImage(t.ImageToInput(p)), p, 1e-9));
      const Vec2 g = t.ImageToGrid(p);
      const Vec2 gm(m.at<double>(0, 0) * p.x() + m.at<double>(0, 1) * p.y() + m.at<double>(0, 2),
                    m.at<double>(1, 0) * p.x() + m.at<double>(1, 1) * p.y() + m.at<double>(1, 2));
      EXPECT_TRUE(VecNear(g, gm, 1e-9));
      const Vec2 pm(mi.at<double>(0, 0) * g.x() + mi.at<double>(0, 2),
                    mi.at<double>(1, 1) * g.y() + mi.at<double>(1, 2));
      EXPECT_TRUE(VecNear(pm, p, 1e-9));
      const Vec2 in(mn.at<double>(0, 0) * p.x() + mn.at<double>(0, 2),
                    mn.at<double>(1, 1) * p.y() + mn.at<double>(1, 2));
      EXPECT_TRUE(VecNear(in, t.ImageToInput(p), 1e-9));
    }
  }
}

TEST(Letterbox, WarpAffinePlacesPixelWhereTheMapSays) {
  // 512x256 image, scale 1, border of 128 rows on top: pixel (10, 20) lands on input (10, 148).
  const auto t = LetterboxTransform::CenterPose(512, 256);
  cv::Mat img(256, 512, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(20, 10) = cv::Vec3b(255, 255, 255);
  cv::Mat out;
  cv::warpAffine(img, out, t.ImageToInputMatrix(), cv::Size(512, 512), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::Mat gray;
  cv::cvtColor(out, gray, cv::COLOR_BGR2GRAY);
  cv::Point loc;
  cv::minMaxLoc(gray, nullptr, nullptr, nullptr, &loc);
  EXPECT_EQ(loc, cv::Point(10, 148));
  EXPECT_TRUE(VecNear(t.ImageToInput(Vec2(10, 20)), Vec2(10, 148), 1e-12));
  EXPECT_EQ(gray.at<unsigned char>(148, 10), 255);
}

TEST(Letterbox, GridMembership) {
  const auto t = LetterboxTransform::CenterPose(640, 480);
  EXPECT_TRUE(t.InGrid(Vec2(0, 0)));
  EXPECT_TRUE(t.InGrid(Vec2(127.99, 127.99)));
  EXPECT_FALSE(t.InGrid(Vec2(128, 5)));
  EXPECT_FALSE(t.InGrid(Vec2(-0.001, 5)));
}

TEST(Letterbox, RejectsBadSizes) {
  try {
    LetterboxTransform::Make(640, 480, 500, 512);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("input_width"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LetterboxTransform::Make(0, 480), InputError);
  EXPECT_THROW(LetterboxTransform::Make(640, 480, 512, 0), InputError);
  EXPECT_THROW(LetterboxTransform::Make(640, kMaxImageSide + 1), InputError);
}

TEST(Letterbox, JsonRoundTripAndStrictness) {
  const auto t = LetterboxTransform::Make(800, 600, 384, 512, ResizeMode::kStretch);
  const Json j = Json::parse(DumpJson(t.ToJson()));
  EXPECT_EQ(LetterboxTransform::FromJson(j, JsonPath("t.json")), t);
  Json bad = j;
  bad["extra"] = 1;
  EXPECT_THROW(LetterboxTransform::FromJson(bad, JsonPath("t.json")), InputError);
  bad = j;
  bad["mode"] = "crop";
  try {
    LetterboxTransform::FromJson(bad, JsonPath("t.json"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("mode"), std::string::npos);
  }
  bad = j;
  bad["input_width"] = 100;
  EXPECT_THROW(LetterboxTransform::FromJson(bad, JsonPath("t.json")), InputError);
}

}  // namespace
}  // namespace cpsim
