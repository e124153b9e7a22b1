#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "pipeline/core/error.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/heads/oracle.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeIntrinsics;
using testing::MakeObject;
using testing::VecNear;

// ---- Oracle round trip: heads from ground truth decode back to it. ----

struct RoundTripCase {
  int image_w, image_h, input_w, input_h;
  ResizeMode mode;
};

class OracleRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(OracleRoundTrip, KeypointsEqualGroundTruth) {
  const RoundTripCase c = GetParam();
  const Intrinsics K = MakeIntrinsics(c.image_w, c.image_h, 0.9 * std::max(c.image_w, c.image_h));
  const FrameAnnotation f =
      MakeFrame(K, {MakeObject(K, Vec3(0.03, 0.02, 1.6), Vec3(0.30, 0.40, 0.22), 35.0, 25.0, 1)});
  const auto tr = LetterboxTransform::Make(c.image_w, c.image_h, c.input_w, c.input_h, c.mode);
  const ObjectAnnotation& o = f.objects[0];
  // Precondition for exact heatmap points: the 8 corners fall in 8 different cells
  // (hp_offset is shared by the 8 channels) and all lie inside the image.
  std::set<std::pair<int, int>> cells;
  for (int j = 0; j < 8; ++j) {
    const Vec2 g = tr.ImageToGrid(o.keypoints_2d[static_cast<size_t>(j + 1)]);
    cells.insert({static_cast<int>(std::floor(g.x())), static_cast<int>(std::floor(g.y()))});
    ASSERT_TRUE(K.Contains(o.keypoints_2d[static_cast<size_t>(j + 1)]));
  }
  ASSERT_EQ(cells.size(), 8u);
  const Heads heads = EncodeOracle(f, tr);
  for (Strategy s :
       {Strategy::kDispHeatmap, Strategy::kHeatmap, Strategy::kDistance, Strategy::kDisplacement}) {
    DecodeOptions opt;
    opt.strategy = s;
    const DecodeResult r = Decode(heads, opt);
    ASSERT_EQ(r.detections.size(), 1u) << StrategyName(s);
    const Detection& d = r.detections[0];
    EXPECT_EQ(d.score, 1.0);
    const double px_tol =
        1e-4 / std::min(tr.scale_x(), tr.scale_y()) * kOutputStride;  // 1e-4 grid px in pixels
    for (int j = 0; j < 8; ++j) {
      const Vec2 gt_px = o.keypoints_2d[static_cast<size_t>(j + 1)];
      const Vec2 gt = tr.ImageToGrid(gt_px);
      const size_t js = static_cast<size_t>(j);
      EXPECT_TRUE(VecNear(d.grid.kps_displacement_mean[js], gt, 1e-4)) << StrategyName(s) << " disp " << j;
      EXPECT_TRUE(VecNear(d.grid.kps_heatmap[js], gt, 1e-4)) << StrategyName(s) << " heatmap " << j;
      EXPECT_TRUE(VecNear(d.grid.kps[js], gt, 1e-4)) << StrategyName(s) << " kps " << j;
      EXPECT_TRUE(VecNear(d.kps_displacement_mean[js], gt_px, px_tol)) << "image px " << j;
      EXPECT_TRUE(VecNear(d.kps_heatmap[js], gt_px, px_tol)) << "image px " << j;
      if (s == Strategy::kDispHeatmap) {
        EXPECT_TRUE(VecNear(d.kps_heatmap_mean[js], gt_px, px_tol));
      }
    }
    const size_t want_points = s == Strategy::kDispHeatmap ? 16u : 8u;
    ASSERT_EQ(d.points.size(), want_points) << StrategyName(s);
    for (size_t i = 0; i < d.points.size(); ++i) {
      const Vec2 gt_px = o.keypoints_2d[static_cast<size_t>(d.point_vertex[i] + 1)];
      EXPECT_TRUE(VecNear(d.points[i], gt_px, px_tol)) << StrategyName(s) << " point " << i;
    }
    EXPECT_TRUE(VecNear(d.obj_scale, RelativeDims(o.dims), 1e-6));
    // The box is the clipped bounds of the projected corners (in image pixels).
    double x0 = 1e9, x1 = -1e9;
    for (int j = 1; j <= 8; ++j) {
      x0 = std::min(x0, o.keypoints_2d[static_cast<size_t>(j)].x());
      x1 = std::max(x1, o.keypoints_2d[static_cast<size_t>(j)].x());
    }
    EXPECT_NEAR(d.bbox.x_min, x0, px_tol);
    EXPECT_NEAR(d.bbox.x_max, x1, px_tol);
  }
}

INSTANTIATE_TEST_SUITE_P(ImagesAndPreprocessing, OracleRoundTrip,
                         ::testing::Values(RoundTripCase{512, 512, 512, 512, ResizeMode::kLetterbox},
                                           RoundTripCase{640, 480, 512, 512, ResizeMode::kLetterbox},
                                           RoundTripCase{600, 800, 512, 512, ResizeMode::kLetterbox},
                                           RoundTripCase{640, 480, 512, 512, ResizeMode::kStretch},
                                           RoundTripCase{1280, 720, 640, 384, ResizeMode::kLetterbox},
                                           RoundTripCase{800, 600, 384, 512, ResizeMode::kStretch}),
                         [](const auto& info) {
                           const RoundTripCase& c = info.param;
                           return std::to_string(c.image_w) + "x" + std::to_string(c.image_h) + "_to_" +
                                  std::to_string(c.input_w) + "x" + std::to_string(c.input_h) +
                                  (c.mode == ResizeMode::kLetterbox ? "_letterbox" : "_stretch");
                         });

TEST(OracleRoundTrip, WrongTransformShiftsKeypoints) {
  // The failure cpsim prevents by carrying the transform: heads of a stretched
  // image decoded as if letterboxed land elsewhere.
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  Heads heads = EncodeOracle(f, LetterboxTransform::Make(640, 480, 512, 512, ResizeMode::kStretch));
  const Vec2 right = Decode(heads).detections.at(0).kps_displacement_mean[0];
  heads.transform = LetterboxTransform::CenterPose(640, 480);
  const Vec2 wrong = Decode(heads).detections.at(0).kps_displacement_mean[0];
  EXPECT_TRUE(VecNear(right, f.objects[0].keypoints_2d[1], 1e-3));
  EXPECT_GT((wrong - right).norm(), 5.0);
}

// ---- Several objects. ----

TEST(MultiObject, TwoSeparateObjectsGiveTwoDetections) {
  const Intrinsics K = MakeIntrinsics(640, 480, 576);
  const FrameAnnotation f =
      MakeFrame(K, {MakeObject(K, Vec3(-0.5, 0.0, 2.0), Vec3(0.3, 0.4, 0.3), 20, 25, 1),
                    MakeObject(K, Vec3(0.5, 0.1, 2.0), Vec3(0.4, 0.3, 0.2), -30, 20, 2)});
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads heads = EncodeOracle(f, tr);
  for (Strategy s : {Strategy::kDispHeatmap, Strategy::kDistance, Strategy::kSampling}) {
    DecodeOptions opt;
    opt.strategy = s;
    const DecodeResult r = Decode(heads, opt);  // returns: soft-NMS terminated
    ASSERT_EQ(r.detections.size(), 2u) << StrategyName(s);
    EXPECT_EQ(r.num_suppressed, 0);
    EXPECT_EQ(IouPlusOne(r.detections[0].bbox, r.detections[1].bbox), 0.0);
    for (const Detection& d : r.detections) {
      EXPECT_EQ(d.score, 1.0);  // no overlap: no decay
      const ObjectAnnotation& o = d.ct.x() < 320 ? f.objects[0] : f.objects[1];
      for (int j = 0; j < 8; ++j) {
        EXPECT_TRUE(VecNear(d.kps_displacement_mean[static_cast<size_t>(j)],
                            o.keypoints_2d[static_cast<size_t>(j + 1)], 1e-3));
      }
    }
  }
}

TEST(MultiObject, TwoOverlappingObjectsGiveTwoDetections) {
  const Intrinsics K = MakeIntrinsics(640, 480, 576);
  const FrameAnnotation f =
      MakeFrame(K, {MakeObject(K, Vec3(-0.08, 0.0, 2.0), Vec3(0.3, 0.4, 0.3), 20, 25, 1),
                    MakeObject(K, Vec3(0.12, 0.05, 2.3), Vec3(0.4, 0.3, 0.25), -30, 20, 2)});
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads heads = EncodeOracle(f, tr);
  const DecodeResult r = Decode(heads);
  ASSERT_EQ(r.detections.size(), 2u);
  const double iou = IouPlusOne(r.detections[0].bbox, r.detections[1].bbox);
  ASSERT_GT(iou, 0.2);  // they really overlap
  // The first keeps its score; the second decays by exp(-IoU^2 / 0.5).
  EXPECT_DOUBLE_EQ(r.detections[0].score, 1.0);
  EXPECT_NEAR(r.detections[1].score, std::exp(-iou * iou / 0.5), 1e-12);
  // Each detection's displacement keypoints are its own object's.
  for (const Detection& d : r.detections) {
    const ObjectAnnotation* best = nullptr;
    double err = 1e9;
    for (const auto& o : f.objects) {
      double e = 0;
      for (int j = 0; j < 8; ++j)
        e = std::max(
            e, (d.kps_displacement_mean[static_cast<size_t>(j)] - o.keypoints_2d[static_cast<size_t>(j + 1)])
                   .norm());
      if (e < err) err = e, best = &o;
    }
    EXPECT_LT(err, 1e-3) << best->instance_id;
  }
  EXPECT_NE(r.detections[0].ct.x(), r.detections[1].ct.x());
}

// ---- Soft-NMS. ----

TEST(SoftNms, RunsPerClass) {
  // Two identical boxes of different classes do not suppress each other; of the same class they do.
  Heads h = Heads::Zeros(LetterboxTransform::CenterPose(512, 512), 2);
  h.hm.at(0, 50, 50) = 0.9f;
  h.hm.at(1, 50, 50) = 0.8f;
  h.hm.at(1, 90, 90) = 0.7f;
  for (int y : {50, 90})
    for (int x : {50, 90}) h.wh.at(0, y, x) = h.wh.at(1, y, x) = 10;
  const DecodeResult r = Decode(h);
  ASSERT_EQ(r.detections.size(), 3u);
  EXPECT_EQ(r.detections[0].class_id, 0);
  EXPECT_EQ(r.detections[1].class_id, 1);
  EXPECT_FLOAT_EQ(static_cast<float>(r.detections[1].score), 0.8f);
  Heads same = Heads::Zeros(LetterboxTransform::CenterPose(512, 512), 1);
  same.hm.at(0, 50, 50) = 0.9f;
  same.hm.at(0, 52, 50) = 0.8f;  // same box size, 2 cells lower: large overlap
  for (int y : {50, 52}) same.wh.at(0, y, 50) = same.wh.at(1, y, 50) = 10;
  const DecodeResult q = Decode(same);
  ASSERT_EQ(q.detections.size(), 2u);
  EXPECT_LT(q.detections[1].score, 0.8 * 0.5);
}

TEST(SoftNms, HandComputedDecayAndOrder) {
  // A = [0, 0, 9, 9], B = [5, 0, 14, 9]: "+1" areas 100, I = 5 * 10, IoU = 50 / 150 = 1/3.
  const Box2 a{0, 0, 9, 9}, b{5, 0, 14, 9}, c{100, 100, 120, 130};
  EXPECT_DOUBLE_EQ(IouPlusOne(a, b), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(IouPlusOne(a, c), 0.0);
  // Touching under the +1 convention: [0, 9] and [10, 19] have iw = 0: no overlap;
  // [0, 9] and [9, 18] have iw = 1.
  EXPECT_DOUBLE_EQ(IouPlusOne(a, Box2{10, 0, 19, 9}), 0.0);
  EXPECT_DOUBLE_EQ(IouPlusOne(a, Box2{9, 0, 18, 9}), 10.0 / 190.0);
  SoftNmsResult r;
  SoftNmsGaussian({c, a, b}, {0.5, 0.8, 0.9}, 0.5, 0.3, &r);
  ASSERT_EQ(r.kept, (std::vector<int>{2, 1, 0}));
  EXPECT_DOUBLE_EQ(r.scores[0], 0.9);
  EXPECT_DOUBLE_EQ(r.scores[1], 0.8 * std::exp(-(1.0 / 9.0) / 0.5));  // 0.6406
  EXPECT_DOUBLE_EQ(r.scores[2], 0.5);
  // Identical boxes: exp(-1 / 0.5) = 0.135 decays 0.9 below 0.3: removed.
  SoftNmsGaussian({a, a}, {1.0, 0.9}, 0.5, 0.3, &r);
  EXPECT_EQ(r.kept, (std::vector<int>{0}));
  EXPECT_EQ(r.removed, 1);
}

TEST(SoftNms, TerminatesOnSeparateBoxesAndManyBoxes) {
  SoftNmsResult r;
  // NVIDIA's port loops forever on exactly this input.
  SoftNmsGaussian({Box2{0, 0, 10, 10}, Box2{50, 50, 60, 60}}, {0.9, 0.8}, 0.5, 0.3, &r);
  EXPECT_EQ(r.kept.size(), 2u);
  EXPECT_EQ(r.overlap_tests, 1);
  std::vector<Box2> boxes;
  std::vector<double> scores;
  for (int i = 0; i < 200; ++i) {
    boxes.push_back(Box2{static_cast<double>(i % 20) * 7, static_cast<double>(i / 20) * 9, i % 20 * 7 + 12.0,
                         i / 20 * 9 + 15.0});
    scores.push_back(0.31 + 0.003 * ((i * 37) % 200));
  }
  SoftNmsGaussian(boxes, scores, 0.5, 0.3, &r);
  EXPECT_LE(r.overlap_tests, 200LL * 199 / 2);
  EXPECT_EQ(static_cast<int>(r.kept.size()) + r.removed, 200);
  for (size_t i = 1; i < r.kept.size(); ++i) EXPECT_GE(r.scores[i], 0.3);
  SoftNmsGaussian({}, {}, 0.5, 0.3, &r);
  EXPECT_TRUE(r.kept.empty());
}

// ---- Rules on hand-made heads. ----

// Heads with one detection at cell (cx, cy) with box wh and displacement points
// d[j] (grid), and one vertex peak per channel at p[j] with score s[j] (<= 0: none).
Heads HandHeads(int cx, int cy, Vec2 wh, const std::array<Vec2, 8>& d, const std::array<Vec2, 8>& p,
                const std::array<float, 8>& s, float centre_score = 0.9f) {
  Heads h = Heads::Zeros(LetterboxTransform::CenterPose(512, 512));
  h.hm.at(0, cy, cx) = centre_score;
  h.wh.at(0, cy, cx) = static_cast<float>(wh.x());
  h.wh.at(1, cy, cx) = static_cast<float>(wh.y());
  for (int j = 0; j < 8; ++j) {
    h.hps.at(2 * j, cy, cx) = static_cast<float>(d[static_cast<size_t>(j)].x() - cx);
    h.hps.at(2 * j + 1, cy, cx) = static_cast<float>(d[static_cast<size_t>(j)].y() - cy);
    if (s[static_cast<size_t>(j)] <= 0) continue;
    const Vec2 q = p[static_cast<size_t>(j)];
    const int qx = static_cast<int>(std::floor(q.x())), qy = static_cast<int>(std::floor(q.y()));
    h.hm_hp.at(j, qy, qx) = s[static_cast<size_t>(j)];
    h.hp_offset.at(0, qy, qx) = static_cast<float>(q.x() - qx);
    h.hp_offset.at(1, qy, qx) = static_cast<float>(q.y() - qy);
  }
  for (int k = 0; k < 3; ++k) h.scale.at(k, cy, cx) = 1.0f;
  return h;
}

std::array<Vec2, 8> Corners(Vec2 c, double half) {
  std::array<Vec2, 8> d;
  for (int j = 0; j < 8; ++j)
    d[static_cast<size_t>(j)] =
        c + Vec2((j & 4) ? half : -half, (j & 2) ? -half : half) * ((j & 1) ? 1.0 : 0.8);
  return d;
}

TEST(Rules, DistanceRuleAndHeatmapMeanFilter) {
  // Box centred at (60, 60), 20 x 20: l = t = 50, r = b = 70; 0.3 * 20 = 6, 0.5 * 20 = 10.
  const std::array<Vec2, 8> d = Corners(Vec2(60, 60), 9);
  std::array<Vec2, 8> p = d;
  std::array<float, 8> s;
  s.fill(0.8f);
  p[0] = d[0] + Vec2(2.0, 0.0);  // close: heatmap wins in both rules
  p[1] = d[1] + Vec2(7.5, 0.0);  // 7.5 > 6: rule 6 falls back; 7.5 < 10: rule 7 keeps it
  p[2] =
      d[2] +
      Vec2(0.0,
           -4.0);  // outside the box (y < 50) by a little: rule 6 falls back; rule 7 keeps (y > 0.8 t = 40)
  s[3] = 0.05f;    // below 0.1: invalid peak (no peak at all for vertex 3)
  p[4] = d[4] + Vec2(11.0, 0.0);  // beyond 10: rejected by both (but it is still the nearest peak)
  s[5] = 0.0f;                    // missing peak
  const Heads h = HandHeads(60, 60, Vec2(20, 20), d, p, s);
  DecodeOptions o;
  const auto dets = Decoder(o).DecodeCandidates(h, 0.05);
  ASSERT_EQ(dets.size(), 1u);
  const GridDetection& g = dets[0].grid;
  const Vec2 inv(kInvalidKeypoint, kInvalidKeypoint);
  EXPECT_TRUE(VecNear(g.kps[0], p[0], 1e-5));
  EXPECT_TRUE(VecNear(g.kps[1], d[1], 1e-5));
  EXPECT_TRUE(VecNear(g.kps[2], d[2], 1e-5));
  EXPECT_TRUE(VecNear(g.kps[3], d[3], 1e-5));
  EXPECT_TRUE(VecNear(g.kps[4], d[4], 1e-5));
  EXPECT_TRUE(VecNear(g.kps[5], d[5], 1e-5));
  EXPECT_TRUE(VecNear(g.kps_heatmap_mean[0], p[0], 1e-5));
  EXPECT_TRUE(VecNear(g.kps_heatmap_mean[1], p[1], 1e-5));
  EXPECT_TRUE(VecNear(g.kps_heatmap_mean[2], p[2], 1e-5));
  EXPECT_EQ(g.kps_heatmap_mean[3], inv);
  EXPECT_EQ(g.kps_heatmap_mean[4], inv);
  EXPECT_EQ(g.kps_heatmap_mean[5], inv);
  EXPECT_TRUE(VecNear(g.kps_heatmap[4], p[4], 1e-5));  // nearest peak, whatever its distance
  EXPECT_EQ(g.kps_heatmap[5], inv);
  EXPECT_EQ(dets[0].kps_heatmap_score[5], -1.0);
  EXPECT_NEAR(dets[0].kps_heatmap_score[0], 0.8, 1e-7);
  // Disp.+Heatmap: 8 displacement points + the 5 valid rule-7 points, interleaved.
  const std::vector<int> want_vertices = {0, 0, 1, 1, 2, 2, 3, 4, 5, 6, 6, 7, 7};
  EXPECT_EQ(dets[0].point_vertex, want_vertices);
  // Heatmap strategy: the nearest valid peaks, vertices 3 and 5 dropped.
  o.strategy = Strategy::kHeatmap;
  const auto hd = Decoder(o).DecodeCandidates(h, 0.05);
  EXPECT_EQ(hd[0].point_vertex, (std::vector<int>{0, 1, 2, 4, 6, 7}));
  EXPECT_EQ(hd[0].grid.kps[3], inv);
  // Sentinels survive the mapping to image pixels.
  EXPECT_EQ(dets[0].kps_heatmap_mean[3], inv);
  EXPECT_EQ(hd[0].kps[5], inv);
}

TEST(Rules, AbsoluteBoxFactorsVersusRelativeMargin) {
  // Rule 7's box test on a 10 x 10 box. Far from the origin (centre (105, 60):
  // l = 100) the reference's 0.8 l = 80 accepts a heatmap point at x = 95, 5
  // cells left of the box, while the relative rule (margin 0.2 w = 2: x > 98)
  // rejects it. Near the origin (centre (10, 60): l = 5) the reference's
  // 0.8 l = 4 is tighter than the relative 5 - 2 = 3: x = 3.5 flips the verdicts.
  std::array<float, 8> s;
  s.fill(0.9f);
  auto kept = [&](Vec2 centre, double x, MeanBoxRule rule) {
    const std::array<Vec2, 8> d = Corners(centre, 4);
    std::array<Vec2, 8> p = d;
    p[0] = Vec2(x, d[0].y());  // y stays inside the box
    DecodeOptions o;
    o.mean_box_rule = rule;
    o.mean_distance_fraction = 10;  // isolate the box test
    const auto dets = Decoder(o).DecodeCandidates(
        HandHeads(static_cast<int>(centre.x()), static_cast<int>(centre.y()), Vec2(10, 10), d, p, s), 0.05);
    return !IsInvalidKeypoint(dets.at(0).grid.kps_heatmap_mean[0]);
  };
  EXPECT_TRUE(kept(Vec2(105, 60), 95.0, MeanBoxRule::kReferenceAbsolute));
  EXPECT_FALSE(kept(Vec2(105, 60), 95.0, MeanBoxRule::kRelative));
  EXPECT_TRUE(kept(Vec2(105, 60), 98.5, MeanBoxRule::kRelative));
  EXPECT_FALSE(kept(Vec2(10, 60), 3.5, MeanBoxRule::kReferenceAbsolute));
  EXPECT_TRUE(kept(Vec2(10, 60), 3.5, MeanBoxRule::kRelative));
  EXPECT_TRUE(kept(Vec2(10, 60), 4.5, MeanBoxRule::kReferenceAbsolute));
}

TEST(Rules, PlateausKeepAllAndTopK) {
  Heads h = Heads::Zeros(LetterboxTransform::CenterPose(512, 512));
  h.hm.at(0, 10, 10) = 0.7f;
  h.hm.at(0, 10, 11) = 0.7f;  // plateau: both are peaks
  h.hm.at(0, 40, 40) = 0.6f;
  h.hm.at(0, 40, 41) = 0.5f;  // suppressed by its neighbour
  for (int y : {10, 40})
    for (int x : {10, 11, 40, 41}) h.wh.at(0, y, x) = h.wh.at(1, y, x) = 4;
  DecodeOptions o;
  auto d = Decoder(o).DecodeCandidates(h, 0.05);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].cell_x, 10);  // ties: lower index first
  EXPECT_EQ(d[1].cell_x, 11);
  EXPECT_EQ(d[2].cell_x, 40);
  EXPECT_EQ(d[2].rank, 2);
  o.top_k = 2;
  d = Decoder(o).DecodeCandidates(h, 0.05);
  EXPECT_EQ(d.size(), 2u);
  // Nothing above the keep threshold: an empty, valid result.
  Heads empty = Heads::Zeros(LetterboxTransform::CenterPose(512, 512));
  EXPECT_TRUE(Decode(empty).detections.empty());
}

TEST(Rules, TorchBoolMaskBugMakesDispHeatmapDisplacement) {
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  const Heads heads = EncodeOracle(f, LetterboxTransform::CenterPose(640, 480));
  DecodeOptions o;
  o.emulate_torch_bool_mask_bug = true;
  const Detection d = Decode(heads, o).detections.at(0);
  ASSERT_EQ(d.points.size(), 8u);
  for (size_t j = 0; j < 8; ++j) {
    EXPECT_TRUE(IsInvalidKeypoint(d.kps_heatmap_mean[j]));
    EXPECT_EQ(d.points[j], d.kps_displacement_mean[j]);
  }
  EXPECT_EQ(Decode(heads).detections.at(0).points.size(), 16u);
}

// ---- Sampling. ----

TEST(Sampling, SeededMixtureWithRealSpreads) {
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  const Heads heads = EncodeOracle(f, tr);
  DecodeOptions o;
  o.strategy = Strategy::kSampling;
  o.sampling_seed = 3;
  const Detection d = Decode(heads, o, 17).detections.at(0);
  ASSERT_EQ(d.points.size(), 160u);
  for (size_t i = 0; i < 160; ++i) EXPECT_EQ(d.point_vertex[i], static_cast<int>(i / 20));
  // Same seed and frame: same points; another frame key: different points.
  EXPECT_EQ(Decode(heads, o, 17).detections.at(0).points, d.points);
  EXPECT_NE(Decode(heads, o, 18).detections.at(0).points, d.points);
  // The oracle's heatmap and displacement estimates coincide, so the samples
  // scatter around the true corner with the mixture's spread: the heatmap peak
  // spread is the Gaussian's sigma = (2r + 1) / 6 and s_d = 0.03 max(w, h).
  const auto targets = OracleTargets(f, tr);
  const double sigma_h = (2 * targets[0].radius + 1) / 6.0;
  const double sigma_d = std::max(0.25, 0.03 * std::max(targets[0].box.Width(), targets[0].box.Height()));
  const double expect_var = 0.5 * sigma_h * sigma_h + 0.5 * sigma_d * sigma_d;  // per axis
  double sum2 = 0;
  Vec2 mean = Vec2::Zero();
  for (size_t i = 0; i < 160; ++i) {
    const Vec2 e = d.grid.points[i] -
                   tr.ImageToGrid(f.objects[0].keypoints_2d[static_cast<size_t>(d.point_vertex[i] + 1)]);
    sum2 += e.squaredNorm();
    mean += e;
  }
  const double var = sum2 / (2 * 160);
  // 320 squared normal draws: the variance estimate is within +-25% with
  // probability > 0.999 (chi-square, 320 degrees of freedom: sd 7.9%).
  EXPECT_NEAR(var / expect_var, 1.0, 0.25) << "var " << var << " expected " << expect_var;
  EXPECT_LT((mean / 160).norm(), 4 * std::sqrt(expect_var / 160));
  // The heatmap peak spread is measured, not assumed.
  const int px = static_cast<int>(std::floor(tr.ImageToGrid(f.objects[0].keypoints_2d[1]).x()));
  const int py = static_cast<int>(std::floor(tr.ImageToGrid(f.objects[0].keypoints_2d[1]).y()));
  EXPECT_NEAR(PeakSpread(heads.hm_hp, 0, px, py), sigma_h, 1e-5);
}

TEST(PeakSpread, EdgeCases) {
  Tensor3f m(1, 5, 5);
  m.at(0, 2, 2) = 1.0f;  // a single-cell spike: zero spread
  EXPECT_EQ(PeakSpread(m, 0, 2, 2), 0.0);
  m.Fill(0.5f);  // flat: infinite
  EXPECT_TRUE(std::isinf(PeakSpread(m, 0, 2, 2)));
  Tensor3f g(1, 9, 9);
  DrawGaussian(g, 0, 0, 4, 3, 0.8);  // at the border: mirrored neighbour
  EXPECT_NEAR(PeakSpread(g, 0, 0, 4), 7.0 / 6.0, 1e-5);
}

// ---- .npy round trip through the decoder. ----

TEST(NpyDecode, DumpLoadDecodeGivesIdenticalDetections) {
  const FrameAnnotation f = testing::OneBoxFrame(640, 480);
  const Heads heads = EncodeOracle(f, LetterboxTransform::Make(640, 480, 512, 384, ResizeMode::kStretch));
  const auto dir = testing::TestTempDir() / "heads";
  WriteHeadsNpy(dir, heads);
  const Heads back = ReadHeadsNpy(dir, std::nullopt);
  for (Strategy s : {Strategy::kDispHeatmap, Strategy::kSampling}) {
    DecodeOptions o;
    o.strategy = s;
    const DecodeResult a = Decode(heads, o), b = Decode(back, o);
    ASSERT_EQ(a.detections.size(), b.detections.size());
    for (size_t i = 0; i < a.detections.size(); ++i) {
      EXPECT_EQ(a.detections[i].score, b.detections[i].score);
      EXPECT_EQ(a.detections[i].points, b.detections[i].points);
      EXPECT_EQ(a.detections[i].kps_heatmap_mean, b.detections[i].kps_heatmap_mean);
      EXPECT_EQ(a.detections[i].bbox.x_min, b.detections[i].bbox.x_min);
    }
  }
}

// ---- Bad input. ----

TEST(DecodeErrors, OptionsAndHeads) {
  DecodeOptions o;
  o.top_k = 0;
  try {
    Decoder d(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("top_k"), std::string::npos);
  }
  o = DecodeOptions();
  o.soft_nms_sigma = 0;
  EXPECT_THROW(Decoder d(o), InputError);
  o = DecodeOptions();
  o.sampling_max_sigma = 0.1;  // below the min
  EXPECT_THROW(Decoder d(o), InputError);
  EXPECT_THROW(ParseStrategy("mean"), InputError);
  EXPECT_EQ(ParseStrategy("disp_heatmap"), Strategy::kDispHeatmap);
  // NaN read at a peak, a wrong head shape, a heatmap above 1.
  Heads h = HandHeads(60, 60, Vec2(20, 20), Corners(Vec2(60, 60), 9), Corners(Vec2(60, 60), 9),
                      {0.9f, 0.9f, 0.9f, 0.9f, 0.9f, 0.9f, 0.9f, 0.9f});
  Heads bad = h;
  bad.hps.at(3, 60, 60) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(Decode(bad), InputError);
  bad = h;
  bad.scale = Tensor3f(2, 128, 128);
  EXPECT_THROW(Decode(bad), InputError);
  bad = h;
  bad.hm.at(0, 60, 60) = 3.0f;
  EXPECT_THROW(Decode(bad), InputError);
  bad = h;
  bad.transform = LetterboxTransform::Make(512, 512, 640, 512);
  EXPECT_THROW(Decode(bad), InputError);
}

}  // namespace
}  // namespace cpsim
