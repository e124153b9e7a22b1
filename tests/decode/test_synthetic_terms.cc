// One test per error term of the synthetic network (pipeline/heads/
// synthetic_network.h): each term, switched on alone over the oracle preset,
// moves what it should and nothing else, as seen through the decoder.
// Statistical tests run over many frames (each frame draws new errors) and
// state their tolerance: at least 4 standard errors of the estimate.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/decode/decoder.h"
#include "pipeline/heads/synthetic_network.h"
#include "tests/heads/annotation_builder.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeIntrinsics;
using testing::MakeObject;
using testing::VecNear;

const LetterboxTransform kTr = LetterboxTransform::CenterPose(640, 480);

SyntheticNetwork Only(const std::string& overrides) {
  SyntheticNetworkOptions o = SyntheticPreset("oracle");
  ApplySyntheticOverrides(overrides, &o);
  return SyntheticNetwork(o);
}

std::vector<Detection> Detect(const SyntheticNetwork& net, const FrameAnnotation& f) {
  return Decoder(DecodeOptions{}).DecodeCandidates(net.Run(f, kTr), 0.01);
}

FrameAnnotation Frame(long long index, double visible = 1.0, Vec3 dims = Vec3(0.30, 0.40, 0.22)) {
  FrameAnnotation f = testing::OneBoxFrame(640, 480);
  f.objects[0] = MakeObject(f.intrinsics, Vec3(0.03, 0.02, 1.6), dims, 35.0, 25.0, 1);
  f.objects[0].visible_fraction = visible;
  f.frame_index = index;
  return f;
}

Vec2 GtGrid(const FrameAnnotation& f, int object, int vertex) {
  return kTr.ImageToGrid(
      f.objects[static_cast<size_t>(object)].keypoints_2d[static_cast<size_t>(vertex + 1)]);
}

double Size(const FrameAnnotation& f, int object = 0) {
  const auto t = OracleTargets(f, kTr);
  return std::max(t.at(static_cast<size_t>(object)).box.Width(),
                  t.at(static_cast<size_t>(object)).box.Height());
}

TEST(SyntheticTerms, CentreMissesDependOnVisibleFractionTruncationAndSize) {
  auto miss_rate = [](const SyntheticNetwork& net, double visible, double truncation, int n) {
    int missed = 0;
    for (int i = 0; i < n; ++i) {
      FrameAnnotation f = Frame(i, visible);
      f.objects[0].truncation_fraction = truncation;
      missed += Detect(net, f).empty() ? 1 : 0;
    }
    return static_cast<double>(missed) / n;
  };
  const int n = 300;
  const SyntheticNetwork occ = Only("miss_occluded=0.8");
  EXPECT_EQ(miss_rate(occ, 1.0, 0.0, 100), 0.0);  // fully visible: never missed
  // P = 0.8 (1 - 0.25) = 0.6; standard error sqrt(0.24 / 300) = 0.028.
  EXPECT_NEAR(miss_rate(occ, 0.25, 0.0, n), 0.6, 0.12);
  EXPECT_NEAR(miss_rate(Only("miss_truncated=0.5"), 1.0, 0.5, n), 0.25, 0.10);
  // Smallness s = 1 - sqrt(w h) / small_size.
  const auto t = OracleTargets(Frame(0), kTr).at(0);
  const double s = 1.0 - std::sqrt(t.box.Width() * t.box.Height()) / 100.0;
  ASSERT_GT(s, 0.3);
  EXPECT_NEAR(miss_rate(Only("miss_small=0.8,small_size=100"), 1.0, 0.0, n), 0.8 * s, 0.12);
  EXPECT_NEAR(miss_rate(Only("miss_base=0.3"), 1.0, 0.0, n), 0.3, 0.11);
}

TEST(SyntheticTerms, FalsePositivesAddDetections) {
  const SyntheticNetwork net = Only("fp_rate=2,fp_near_object=0,fp_score_min=0.5,fp_score_max=0.9");
  const int n = 300;
  double extra = 0, fps = 0;
  int true_found = 0;
  for (int i = 0; i < n; ++i) {
    const FrameAnnotation f = Frame(i);
    for (const auto& t : net.Targets(f, kTr)) fps += t.false_positive ? 1 : 0;
    const auto d = Detect(net, f);
    extra += static_cast<double>(d.size()) - 1.0;
    for (const auto& x : d) true_found += x.score == 1.0 ? 1 : 0;
  }
  // Poisson(2): the mean count has standard error sqrt(2 / 300) = 0.08.
  EXPECT_NEAR(fps / n, 2.0, 0.33);
  // Decoded: slightly fewer (a false peak can fall under the object's own peak).
  EXPECT_GT(extra / n, 1.6);
  EXPECT_LE(extra, fps);
  EXPECT_EQ(true_found, n);  // the true detection stays
  // Near-object false positives sit around the object (within 2.5 sizes).
  const SyntheticNetwork near = Only("fp_rate=3,fp_near_object=1");
  const double size = Size(Frame(0));
  const Vec2 c = OracleTargets(Frame(0), kTr).at(0).center;
  for (int i = 0; i < 50; ++i) {
    for (const auto& t : near.Targets(Frame(i), kTr)) {
      if (t.false_positive) {
        EXPECT_LT((t.center - c).norm(), 2.5 * size * std::sqrt(2.0));
      }
    }
  }
}

TEST(SyntheticTerms, ConfidenceScoresArePeakHeights) {
  EXPECT_EQ(Detect(Only("score_mean=0.6"), Frame(0)).at(0).score, 0.6f);
  EXPECT_EQ(Detect(Only("score_mean=0.6,score_occluded=0.4"), Frame(0, 0.5)).at(0).score, 0.4f);
  const SyntheticNetwork noisy = Only("score_mean=0.6,score_sigma=0.1");
  const int n = 300;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const double s = Detect(noisy, Frame(i)).at(0).score;
    sum += s;
    sum2 += s * s;
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.6, 0.025);  // standard error 0.006
  EXPECT_NEAR(sd, 0.1, 0.02);     // standard error 0.004
}

TEST(SyntheticTerms, DisplacementNoiseProportionalToSizeLeavesHeatmapPeaks) {
  // Two objects of different sizes.
  const Intrinsics K = MakeIntrinsics(640, 480, 576);
  auto frame = [&](long long i) {
    return MakeFrame(K,
                     {MakeObject(K, Vec3(-0.35, 0.0, 1.5), Vec3(0.3, 0.4, 0.3), 20, 25, 1),
                      MakeObject(K, Vec3(0.5, 0.1, 3.0), Vec3(0.3, 0.3, 0.2), -30, 20, 2)},
                     i);
  };
  const SyntheticNetwork noisy = Only("disp_sigma=0.05");
  const SyntheticNetwork exact = Only("");
  const double size[2] = {Size(frame(0), 0), Size(frame(0), 1)};
  ASSERT_GT(size[0], 1.5 * size[1]);
  double sum2[2] = {0, 0};
  int count[2] = {0, 0};
  for (int i = 0; i < 100; ++i) {
    const FrameAnnotation f = frame(i);
    const auto d = Detect(noisy, f);
    const auto d0 = Detect(exact, f);
    ASSERT_EQ(d.size(), 2u);
    for (size_t k = 0; k < 2; ++k) {
      const int obj = d[k].ct.x() < 320 ? 0 : 1;
      EXPECT_EQ(d[k].grid.ct, d0[k].grid.ct);
      EXPECT_EQ(d[k].grid.kps_heatmap, d0[k].grid.kps_heatmap);  // heatmap peaks untouched
      for (int j = 0; j < 8; ++j) {
        const Vec2 e = d[k].grid.kps_displacement_mean[static_cast<size_t>(j)] - GtGrid(f, obj, j);
        sum2[obj] += e.squaredNorm();
        count[obj] += 2;
      }
    }
  }
  for (int obj = 0; obj < 2; ++obj) {
    const double rms = std::sqrt(sum2[obj] / count[obj]);
    // 1600 draws per object: the RMS estimate has a relative standard error of 1.8%.
    EXPECT_NEAR(rms / (0.05 * size[obj]), 1.0, 0.1) << "object " << obj << " size " << size[obj];
  }
}

TEST(SyntheticTerms, CentrePeakPositionErrorMovesTheCentreAndTheDisplacementWithThePeakCell) {
  const SyntheticNetwork net = Only("center_sigma=0.5");
  const int n = 300;
  double sum2 = 0;
  for (int i = 0; i < n; ++i) {
    const FrameAnnotation f = Frame(i);
    const Vec2 c = OracleTargets(f, kTr).at(0).center;
    const auto d = Detect(net, f).at(0);
    sum2 += (d.grid.ct - c).squaredNorm();
    const Vec2 shift(d.cell_x - std::floor(c.x()), d.cell_y - std::floor(c.y()));
    for (int j = 0; j < 8; ++j) {
      EXPECT_TRUE(
          VecNear(d.grid.kps_displacement_mean[static_cast<size_t>(j)], GtGrid(f, 0, j) + shift, 1e-4));
      EXPECT_TRUE(VecNear(d.grid.kps_heatmap[static_cast<size_t>(j)], GtGrid(f, 0, j), 1e-4));
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / (2 * n)), 0.5, 0.05);  // 600 draws: relative standard error 2.9%
}

TEST(SyntheticTerms, VertexPeakPositionErrorMovesHeatmapPointsOnly) {
  const SyntheticNetwork net = Only("vertex_sigma=0.5");
  const SyntheticNetwork exact = Only("");
  const int n = 100;
  double sum2 = 0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    const FrameAnnotation f = Frame(i);
    const auto d = Detect(net, f).at(0);
    EXPECT_EQ(d.grid.kps_displacement_mean, Detect(exact, f).at(0).grid.kps_displacement_mean);
    for (int j = 0; j < 8; ++j) {
      sum2 += (d.grid.kps_heatmap[static_cast<size_t>(j)] - GtGrid(f, 0, j)).squaredNorm();
      count += 2;
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / count), 0.5, 0.05);  // 1600 draws
}

TEST(SyntheticTerms, MissingPeaksExactlyForFlaggedCorners) {
  FrameAnnotation f = Frame(0);
  auto& flags = f.objects[0].keypoint_flags;
  flags[1 + 1].occluded = true;       // vertex 1
  flags[3 + 1].self_occluded = true;  // vertex 3
  flags[6 + 1].supported = false;     // vertex 6
  auto valid = [&](const std::string& overrides, long long frame) {
    FrameAnnotation g = f;
    g.frame_index = frame;
    const auto d = Detect(Only(overrides), g).at(0);
    std::vector<int> v;
    for (int j = 0; j < 8; ++j) {
      if (!IsInvalidKeypoint(d.grid.kps_heatmap[static_cast<size_t>(j)])) v.push_back(j);
    }
    EXPECT_EQ(d.points.size(), 8 + v.size());  // Disp.+Heatmap: 8 + valid heatmap points
    return v;
  };
  for (long long i = 0; i < 10; ++i) {
    EXPECT_EQ(valid("", i), (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
    EXPECT_EQ(valid("missing_occluded=1", i), (std::vector<int>{0, 2, 3, 4, 5, 6, 7}));
    EXPECT_EQ(valid("missing_self_occluded=1", i), (std::vector<int>{0, 1, 2, 4, 5, 6, 7}));
    EXPECT_EQ(valid("missing_unsupported=1", i), (std::vector<int>{0, 1, 2, 3, 4, 5, 7}));
    EXPECT_TRUE(valid("missing_base=1", i).empty());
  }
  // Kept flagged corners are weak: vertex_score_mean * weak_factor.
  const auto d = Detect(Only("vertex_score_mean=0.8,weak_factor=0.5"), f).at(0);
  for (int j = 0; j < 8; ++j) {
    const bool flagged = j == 1 || j == 3 || j == 6;
    EXPECT_NEAR(d.kps_heatmap_score[static_cast<size_t>(j)], flagged ? 0.4 : 0.8, 1e-6) << j;
  }
  // A probability of 0.5 drops about half of the flagged corners and none of the others.
  int dropped_flagged = 0, dropped_other = 0;
  for (long long i = 0; i < 200; ++i) {
    const auto v = valid("missing_occluded=0.5", i);
    const bool has1 = std::find(v.begin(), v.end(), 1) != v.end();
    dropped_flagged += has1 ? 0 : 1;
    dropped_other += 7 - (static_cast<int>(v.size()) - (has1 ? 1 : 0));
  }
  EXPECT_NEAR(dropped_flagged / 200.0, 0.5, 0.15);  // standard error 0.035
  EXPECT_EQ(dropped_other, 0);
}

TEST(SyntheticTerms, CornersOutsideTheImageGetOnlyWeakOptionalPeaks) {
  FrameAnnotation f = Frame(0);
  // Move the box up so that its top corners leave the image but stay in the letterbox border of the grid.
  f.objects[0] = MakeObject(f.intrinsics, Vec3(0.0, -0.48, 1.6), Vec3(0.30, 0.40, 0.22), 35.0, 25.0, 1);
  const auto t = OracleTargets(f, kTr).at(0);
  std::vector<int> outside;
  for (int j = 0; j < 8; ++j) {
    if (!t.vertex_in_image[static_cast<size_t>(j)] && t.vertex_in_grid[static_cast<size_t>(j)])
      outside.push_back(j);
  }
  ASSERT_FALSE(outside.empty());
  ASSERT_LT(outside.size(), 8u);
  const auto none = Detect(Only(""), f).at(0);
  const auto some = Detect(Only("outside_peak=1,weak_factor=0.5"), f).at(0);
  for (int j = 0; j < 8; ++j) {
    const bool out = std::find(outside.begin(), outside.end(), j) != outside.end();
    const size_t js = static_cast<size_t>(j);
    EXPECT_EQ(IsInvalidKeypoint(none.grid.kps_heatmap[js]), out) << j;
    EXPECT_FALSE(IsInvalidKeypoint(some.grid.kps_heatmap[js])) << j;
    EXPECT_NEAR(some.kps_heatmap_score[js], out ? 0.5 : 1.0, 1e-6) << j;
    if (out) {
      EXPECT_TRUE(VecNear(some.grid.kps_heatmap[js], GtGrid(f, 0, j), 1e-4));
    }
  }
}

TEST(SyntheticTerms, RelativeDimsErrorIsLargerAlongThinAxes) {
  const Vec3 dims(0.1, 0.4, 0.4);  // thin along x
  const SyntheticNetwork net = Only("dims_sigma=0.1");
  const Vec3 truth = RelativeDims(dims);
  const int n = 300;
  double sx = 0, sz = 0;
  for (int i = 0; i < n; ++i) {
    const auto d = Detect(net, Frame(i, 1.0, dims)).at(0);
    EXPECT_FLOAT_EQ(static_cast<float>(d.obj_scale.y()), 1.0f);
    sx += std::pow(std::log(d.obj_scale.x() / truth.x()), 2);
    sz += std::pow(std::log(d.obj_scale.z() / truth.z()), 2);
  }
  // log(x/y) error = s_x n_x - s_y n_y with s_x = 0.1 min(4, (0.4/0.1)^0.5) = 0.2, s_y = s_z = 0.1.
  EXPECT_NEAR(std::sqrt(sx / n), std::sqrt(0.04 + 0.01), 0.025);  // relative standard error 4%
  EXPECT_NEAR(std::sqrt(sz / n), std::sqrt(0.01 + 0.01), 0.016);
}

TEST(SyntheticTerms, YawFlipsOfNearSymmetricObjects) {
  const Vec3 square(0.30, 0.40, 0.31);  // |x - z| / max = 3% < 15%
  const Vec3 oblong(0.40, 0.40, 0.20);
  const FrameAnnotation f = Frame(0, 1.0, square);
  auto d = Detect(Only("yaw_flip=1,yaw_flip_heatmap=0"), f).at(0);
  for (int j = 0; j < 8; ++j) {
    // 180 degrees about y: corner (x, y, z) -> (-x, y, -z) is vertex j ^ 5.
    EXPECT_TRUE(VecNear(d.grid.kps_displacement_mean[static_cast<size_t>(j)], GtGrid(f, 0, j ^ 5), 1e-4))
        << j;
    EXPECT_TRUE(VecNear(d.grid.kps_heatmap[static_cast<size_t>(j)], GtGrid(f, 0, j), 1e-4)) << j;
  }
  d = Detect(Only("yaw_flip=1,yaw_flip_heatmap=1"), f).at(0);
  for (int j = 0; j < 8; ++j) {
    EXPECT_TRUE(VecNear(d.grid.kps_heatmap[static_cast<size_t>(j)], GtGrid(f, 0, j ^ 5), 1e-4)) << j;
  }
  const FrameAnnotation g = Frame(0, 1.0, oblong);
  d = Detect(Only("yaw_flip=1"), g).at(0);
  for (int j = 0; j < 8; ++j) {
    EXPECT_TRUE(VecNear(d.grid.kps_displacement_mean[static_cast<size_t>(j)], GtGrid(g, 0, j), 1e-4)) << j;
  }
  const SyntheticNetwork some = Only("yaw_flip=0.3");
  int flips = 0;
  for (int i = 0; i < 300; ++i) flips += some.Targets(Frame(i, 1.0, square), kTr).at(0).yaw_flipped;
  EXPECT_NEAR(flips / 300.0, 0.3, 0.11);
}

TEST(SyntheticTerms, BoxSizeErrorLeavesKeypoints) {
  const SyntheticNetwork net = Only("wh_sigma=0.1");
  const auto truth = OracleTargets(Frame(0), kTr).at(0).box;
  const auto exact = Detect(Only(""), Frame(0)).at(0);
  double s2 = 0;
  const int n = 300;
  for (int i = 0; i < n; ++i) {
    const auto d = Detect(net, Frame(i)).at(0);
    s2 += std::pow(std::log(d.grid.bbox.Width() / truth.Width()), 2);
    EXPECT_EQ(d.grid.kps_displacement_mean, exact.grid.kps_displacement_mean);
    EXPECT_EQ(d.grid.ct, exact.grid.ct);
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 0.1, 0.016);
}

TEST(SyntheticTerms, BackgroundHeatmapNoiseStaysBelowThresholds) {
  const SyntheticNetwork net = Only("heatmap_noise=0.08");
  const FrameAnnotation f = Frame(0);
  const Heads h = net.Run(f, kTr);
  float mx = 0;
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 128; ++x) mx = std::max(mx, h.hm.at(0, y, x));
  EXPECT_GT(mx, 0.06f);
  EXPECT_LT(mx, 0.08f);
  const auto a = Decode(h), b = Decode(Only("").Run(f, kTr));
  ASSERT_EQ(a.detections.size(), 1u);
  EXPECT_EQ(a.detections[0].points, b.detections[0].points);
  EXPECT_GT(Decoder(DecodeOptions{}).DecodeCandidates(h, 0.05).size(), 10u);  // many weak background peaks
}

}  // namespace
}  // namespace cpsim
