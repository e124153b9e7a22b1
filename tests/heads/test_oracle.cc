#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/heads/heads_viz.h"
#include "pipeline/heads/oracle.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeIntrinsics;
using testing::MakeObject;
using testing::OneBoxFrame;

// docs/reference.md#letterbox written out independently of LetterboxTransform: CenterPose's
// 512 letterbox mapped onto the 128 grid.
Vec2 SpecGrid(const Vec2& px, int W, int H) {
  const double s = std::max(W, H);
  return {(128.0 / s) * (px.x() - W / 2.0) + 64.0, (128.0 / s) * (px.y() - H / 2.0) + 64.0};
}

TEST(GaussianRadius, HandComputedValues) {
  // (h, w) = (10, 10), overlap 0.7: r1 = (20 + sqrt(400 - 4 * 30/1.7)) / 2 = 19.0749,
  // r2 = (40 + sqrt(1600 - 16 * 30)) / 2 = 36.7332,
  // r3 = (b3 + sqrt(b3^2 - 4 a3 c3)) / 2 with a3 = 2.8, b3 = -1.4 * 20 = -28, c3 = -30:
  //    = (-28 + sqrt(784 + 336)) / 2 = 2.7332 (the min; the "/2" form, not /(2 a3)).
  EXPECT_NEAR(GaussianRadius(10, 10, 0.7), 2.73320, 1e-4);
  // (h, w) = (20, 40): b3 = -84, c3 = -240: r3 = (-84 + sqrt(7056 + 2688)) / 2 = 7.3559.
  EXPECT_NEAR(GaussianRadius(20, 40, 0.7), 7.35585, 1e-4);
  EXPECT_NEAR(GaussianRadius(1, 1, 0.7), 0.27332, 1e-4);  // (-2.8 + sqrt(7.84 + 3.36)) / 2
}

TEST(DrawGaussian, KernelValuesClippingAndMax) {
  Tensor3f m(1, 10, 10);
  DrawGaussian(m, 0, 5, 5, 2, 1.0);
  const double sigma = 5.0 / 6.0;
  EXPECT_FLOAT_EQ(m.at(0, 5, 5), 1.0f);
  EXPECT_FLOAT_EQ(m.at(0, 5, 6), static_cast<float>(std::exp(-1.0 / (2 * sigma * sigma))));
  EXPECT_FLOAT_EQ(m.at(0, 7, 7), static_cast<float>(std::exp(-8.0 / (2 * sigma * sigma))));
  EXPECT_EQ(m.at(0, 5, 8), 0.0f);  // outside the 5x5 window
  // Clipped at the corner, and element-wise max with a lower second peak.
  DrawGaussian(m, 0, 0, 0, 2, 0.5);
  EXPECT_FLOAT_EQ(m.at(0, 0, 0), 0.5f);
  DrawGaussian(m, 0, 6, 5, 1, 0.5);
  EXPECT_FLOAT_EQ(m.at(0, 5, 5), 1.0f);
  EXPECT_FLOAT_EQ(m.at(0, 5, 6), std::max(static_cast<float>(std::exp(-1.0 / (2 * sigma * sigma))), 0.5f));
  // Radius 0: a single cell.
  Tensor3f z(1, 3, 3);
  DrawGaussian(z, 0, 1, 1, 0, 1.0);
  EXPECT_EQ(z.at(0, 1, 1), 1.0f);
  EXPECT_EQ(z.at(0, 1, 2), 0.0f);
}

TEST(Oracle, TrainingTargetsOfOneBox) {
  const FrameAnnotation f = OneBoxFrame(640, 480);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads h = EncodeOracle(f, tr);
  h.Check("oracle");
  const ObjectAnnotation& o = f.objects[0];
  // Box from the projected corners (docs/reference.md#training-targets, written
  // out independently).
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
  for (int i = 1; i <= 8; ++i) {
    const Vec2 g = SpecGrid(o.keypoints_2d[static_cast<size_t>(i)], 640, 480);
    x0 = std::min(x0, g.x()), y0 = std::min(y0, g.y()), x1 = std::max(x1, g.x()), y1 = std::max(y1, g.y());
  }
  ASSERT_GT(x0, 0);
  ASSERT_LT(x1, 127);
  const Vec2 c(0.5 * (x0 + x1), 0.5 * (y0 + y1));
  const int cx = static_cast<int>(std::floor(c.x())), cy = static_cast<int>(std::floor(c.y()));
  EXPECT_EQ(h.hm.at(0, cy, cx), 1.0f);
  EXPECT_NEAR(h.reg.at(0, cy, cx), c.x() - cx, 1e-5);
  EXPECT_NEAR(h.reg.at(1, cy, cx), c.y() - cy, 1e-5);
  EXPECT_NEAR(h.wh.at(0, cy, cx), x1 - x0, 1e-5);
  EXPECT_NEAR(h.wh.at(1, cy, cx), y1 - y0, 1e-5);
  const int r = std::max(0, static_cast<int>(GaussianRadius(std::ceil(y1 - y0), std::ceil(x1 - x0), 0.7)));
  ASSERT_GT(r, 0);
  const double sigma = (2 * r + 1) / 6.0;
  EXPECT_FLOAT_EQ(h.hm.at(0, cy, cx + 1), static_cast<float>(std::exp(-1 / (2 * sigma * sigma))));
  EXPECT_EQ(h.hm.at(0, cy, cx + r + 1), 0.0f);
  for (int j = 0; j < 8; ++j) {
    const Vec2 g = SpecGrid(o.keypoints_2d[static_cast<size_t>(j + 1)], 640, 480);
    EXPECT_NEAR(h.hps.at(2 * j, cy, cx), g.x() - cx, 1e-4) << j;
    EXPECT_NEAR(h.hps.at(2 * j + 1, cy, cx), g.y() - cy, 1e-4) << j;
    const int px = static_cast<int>(std::floor(g.x())), py = static_cast<int>(std::floor(g.y()));
    EXPECT_EQ(h.hm_hp.at(j, py, px), 1.0f) << j;
    EXPECT_NEAR(h.hp_offset.at(0, py, px), g.x() - px, 1e-5) << j;
    EXPECT_NEAR(h.hp_offset.at(1, py, px), g.y() - py, 1e-5) << j;
  }
  const Vec3 rel = RelativeDims(o.dims);
  for (int k = 0; k < 3; ++k) EXPECT_FLOAT_EQ(h.scale.at(k, cy, cx), static_cast<float>(rel[k]));
  EXPECT_FLOAT_EQ(h.scale.at(1, cy, cx), 1.0f);
}

TEST(Oracle, ReferenceTruncationZeroesHpOffset) {
  const FrameAnnotation f = OneBoxFrame(640, 480);
  OracleOptions opt;
  opt.reference_truncation = true;
  const Heads h = EncodeOracle(f, LetterboxTransform::CenterPose(640, 480), opt);
  const float* d = h.hp_offset.data();
  for (size_t k = 0; k < h.hp_offset.size(); ++k) ASSERT_EQ(d[k], 0.0f);
  const auto t = OracleTargets(f, LetterboxTransform::CenterPose(640, 480), opt);
  ASSERT_EQ(t.size(), 1u);
  const int cx = static_cast<int>(std::floor(t[0].center.x())),
            cy = static_cast<int>(std::floor(t[0].center.y()));
  for (int c = 0; c < 16; ++c) EXPECT_EQ(h.hps.at(c, cy, cx), std::round(h.hps.at(c, cy, cx))) << c;
  // Without truncation the true fractions are non-zero somewhere.
  const Heads h2 = EncodeOracle(f, LetterboxTransform::CenterPose(640, 480));
  float mx = 0;
  for (size_t k = 0; k < h2.hp_offset.size(); ++k) mx = std::max(mx, h2.hp_offset.data()[k]);
  EXPECT_GT(mx, 0.05f);
}

TEST(Oracle, FootprintFillAndTargetsOnly) {
  const FrameAnnotation f = OneBoxFrame(640, 480);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const auto t = OracleTargets(f, tr);
  const int cx = static_cast<int>(std::floor(t[0].center.x())),
            cy = static_cast<int>(std::floor(t[0].center.y()));
  const Heads h = EncodeOracle(f, tr);
  // A neighbouring cell carries the centre cell's values ("smooth network").
  for (int c = 0; c < 16; ++c) EXPECT_EQ(h.hps.at(c, cy + 1, cx - 1), h.hps.at(c, cy, cx));
  EXPECT_EQ(h.wh.at(0, cy - 2, cx + 2), h.wh.at(0, cy, cx));
  OracleOptions only;
  only.fill_radius = -1;
  const Heads h0 = EncodeOracle(f, tr, only);
  EXPECT_EQ(h0.wh.at(0, cy + 1, cx), 0.0f);
  EXPECT_EQ(h0.wh.at(0, cy, cx), h.wh.at(0, cy, cx));
  int nonzero = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) nonzero += h0.wh.at(0, y, x) != 0.0f;
  EXPECT_EQ(nonzero, 1);
}

// An object given directly by 2D keypoints (z = 1 for all): the centre
// keypoint and the corners placed by hand.
ObjectAnnotation HandObject(const Vec2& centre, const std::array<Vec2, 8>& corners) {
  ObjectAnnotation o;
  o.instance_id = 1;
  o.dims = Vec3(0.2, 0.3, 0.2);
  o.keypoints_2d[0] = centre;
  for (int i = 0; i < 9; ++i) o.keypoints_3d[static_cast<size_t>(i)] = Vec3(0, 0, 1);
  for (int j = 0; j < 8; ++j) o.keypoints_2d[static_cast<size_t>(j + 1)] = corners[static_cast<size_t>(j)];
  return o;
}

TEST(Oracle, SkipRuleCentreOutsideAndFewCorners) {
  const Intrinsics K = MakeIntrinsics(640, 480, 600);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  // Centre outside (x < -0.5), 4 corners inside: skipped.
  std::array<Vec2, 8> c4 = {Vec2(-50, 100), Vec2(-40, 200), Vec2(-60, 150), Vec2(-30, 180),
                            Vec2(20, 110),  Vec2(30, 190),  Vec2(25, 150),  Vec2(35, 170)};
  EXPECT_TRUE(OracleTargets(MakeFrame(K, {HandObject(Vec2(-5, 150), c4)}), tr).empty());
  // 5 corners inside: kept.
  std::array<Vec2, 8> c5 = c4;
  c5[0] = Vec2(5, 100);
  EXPECT_EQ(OracleTargets(MakeFrame(K, {HandObject(Vec2(-5, 150), c5)}), tr).size(), 1u);
  // Centre inside, 4 corners inside: kept.
  EXPECT_EQ(OracleTargets(MakeFrame(K, {HandObject(Vec2(2, 150), c4)}), tr).size(), 1u);
  // Corners outside the image get no vertex peak but keep their displacement.
  const auto t = OracleTargets(MakeFrame(K, {HandObject(Vec2(2, 150), c4)}), tr);
  EXPECT_FALSE(t[0].vertices[0].has_peak);
  EXPECT_TRUE(t[0].vertices[4].has_peak);
  EXPECT_TRUE(testing::VecNear(t[0].displacement[0], tr.ImageToGrid(Vec2(-50, 100)), 1e-12));
  // The box is clipped at grid column 0 on the left... but here the letterbox
  // border leaves room: image x = -60 maps to grid (0.2 (-60 - 320) + 64) = -12 -> clipped to 0.
  EXPECT_DOUBLE_EQ(t[0].box.x_min, 0.0);
}

TEST(Oracle, SkipsObjectsBehindTheCameraAndNonTargets) {
  const Intrinsics K = MakeIntrinsics(640, 480, 600);
  auto a = MakeObject(K, Vec3(0, 0, 1.5), Vec3(0.3, 0.3, 0.3), 10, 20, 1);
  auto behind = MakeObject(K, Vec3(0, 0, 0.05), Vec3(0.3, 0.3, 0.3), 10, 20, 2);
  auto distractor = MakeObject(K, Vec3(0.3, 0, 2), Vec3(0.3, 0.3, 0.3), 10, 20, 3);
  distractor.is_target = false;
  const auto t =
      OracleTargets(MakeFrame(K, {a, behind, distractor}), LetterboxTransform::CenterPose(640, 480));
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].instance_id, 1);
}

TEST(HeadsViz, CentrePeakIsRedAndBorderIsBlack) {
  const FrameAnnotation f = OneBoxFrame(640, 480);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads h = EncodeOracle(f, tr);
  const auto t = OracleTargets(f, tr).at(0);
  const cv::Mat img(480, 640, CV_8UC3, cv::Scalar(150, 150, 150));
  const cv::Mat v = RenderHeatmaps(h, 4, &img);
  ASSERT_EQ(v.cols, 512);
  ASSERT_EQ(v.rows, 512);
  const int cx = static_cast<int>(std::floor(t.center.x())), cy = static_cast<int>(std::floor(t.center.y()));
  const cv::Vec3b peak = v.at<cv::Vec3b>(4 * cy + 1, 4 * cx + 1);
  EXPECT_EQ(peak[2], 255);                                            // red = hm = 1
  EXPECT_EQ(v.at<cv::Vec3b>(4 * 5, 4 * 64), cv::Vec3b(0, 0, 0));      // letterbox border (grid row 5 < 16)
  EXPECT_EQ(v.at<cv::Vec3b>(4 * 100, 4 * 5), cv::Vec3b(50, 50, 50));  // the dimmed image
}

TEST(Oracle, ImageSizeMustMatchTransform) {
  const FrameAnnotation f = OneBoxFrame(640, 480);
  EXPECT_THROW(EncodeOracle(f, LetterboxTransform::CenterPose(800, 600)), InputError);
  OracleOptions bad;
  bad.min_overlap = 1.5;
  try {
    EncodeOracle(f, LetterboxTransform::CenterPose(640, 480), bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("min_overlap"), std::string::npos);
  }
}

}  // namespace
}  // namespace cpsim
