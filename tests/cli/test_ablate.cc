// cpsim ablate: oracle heads are ideal for every category, strategy and dims
// source; every strategy recovers the ground-truth pose from oracle heads; each
// synthetic-network error term moves the metric it should (and leaves alone the
// ones it should not); the paper's Table III columns; determinism of the files.
//
// Data: tests/cli/suite_cache.h's shared suite (all 10 categories, 8 frames
// each, data seed 3, 1 sample per pixel: the heads here read no pixels). The
// synthetic network draws a fixed number of values per term, so switching one
// term changes only that term's errors (docs/synthetic-network.md): the paired
// comparisons below (same frames, same seeds, one parameter changed) have no
// sampling noise from the other terms. Margins were chosen against the values
// measured on this suite and checked on data seeds 5 and 7 (docs/ablation.md).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/heads/synthetic_network.h"
#include "pipeline/report/ablation_report.h"
#include "sim/jobs/ablate_job.h"
#include "sim/jobs/regress_job.h"
#include "tests/cli/suite_cache.h"
#include "tests/testing/matchers.h"

namespace cpsim::cli {
namespace {

namespace fs = std::filesystem;
using M = AblationMetric;

const std::vector<DatasetIndex>& Suite() {
  static const std::vector<DatasetIndex> datasets = OpenDatasets(testing::AllCategoriesSuite());
  return datasets;
}

AblationResult RunGrid(const AblateOptions& o) {
  std::ostringstream log;
  return RunAblation(Suite(), o, log);
}

// Options for one sweep (no Table II / III), base heads synthetic:typical.
AblateOptions SweepOnly(const std::string& term, std::vector<double> levels, SweepSeries series,
                        std::vector<Strategy> strategies = {Strategy::kDisplacement, Strategy::kHeatmap}) {
  AblateOptions o;
  o.infer.heads = ParseHeadSourceSpec("synthetic:typical");
  o.table2 = o.table3 = false;
  o.strategies = std::move(strategies);
  SweepSpec s = *FindDefaultSweep(term);
  s.levels = std::move(levels);
  s.series = series;
  o.sweep_specs = {s};
  o.threads = 2;
  return o;
}

double Value(const AblationConfigResult& r, M m) {
  const std::optional<double> v = r.mean.Get(m);
  EXPECT_TRUE(v.has_value()) << AblationMetricName(m);
  return v.value_or(std::nan(""));
}

// Every metric and count of two configurations equal, bit for bit.
void ExpectSameMetrics(const AblationConfigResult& a, const AblationConfigResult& b,
                       const std::string& what) {
  ASSERT_EQ(a.categories, b.categories) << what;
  for (size_t i = 0; i <= a.categories.size(); ++i) {
    const AblationMetrics& x = i < a.categories.size() ? a.per_category[i] : a.mean;
    const AblationMetrics& y = i < a.categories.size() ? b.per_category[i] : b.mean;
    const std::string cat = i < a.categories.size() ? a.categories[i] : "mean";
    for (int k = 0; k < kNumAblationMetrics; ++k) {
      EXPECT_EQ(x.values[k], y.values[k])
          << what << " " << cat << " " << AblationMetricName(static_cast<M>(k));
    }
    EXPECT_EQ(x.evaluated, y.evaluated) << what << " " << cat;
    EXPECT_EQ(x.matched, y.matched) << what << " " << cat;
  }
}

// ---------------------------------------------------------------------------
// Oracle heads.

// Frames where every target has all 8 corners inside the image: there the
// oracle has a vertex peak for every corner, so every strategy sees exact
// keypoints. (On truncated objects the Heatmap strategy loses the corners that
// have no peak by construction; tested separately below.)
std::vector<DatasetIndex> UntruncatedFrames() {
  std::vector<DatasetIndex> out;
  for (const DatasetIndex& ds : Suite()) {
    DatasetIndex d = ds;
    d.frames.clear();
    for (long long i : ds.frames) {
      const FrameAnnotation gt = ds.ReadFrame(i);
      bool all_in = true;
      for (const ObjectAnnotation* t : gt.Targets()) {
        for (int k = 1; k < kNumKeypoints; ++k) all_in = all_in && t->keypoint_flags[k].in_image;
      }
      if (all_in) d.frames.push_back(i);
    }
    if (!d.frames.empty()) out.push_back(std::move(d));
  }
  return out;
}

// With oracle heads the keypoints are exact up to two properties of the heads
// themselves: (1) float32 storage; (2) hp_offset is ONE 2-channel map shared by
// the 8 vertex heatmaps (docs/reference.md#heads), filled around each vertex cell, so where
// two corners of an object land in the same or neighbouring cells (a thin or
// edge-on object) one corner's heatmap point carries the other's sub-cell
// offset: off by up to one grid cell (6.25 px here). Displacement does not read
// hp_offset and is exact everywhere; the tolerances of the heatmap-based
// strategies allow (2).
TEST(AblateOracle, EveryMetricIdealForEveryCategoryStrategyAndDims) {
  const std::vector<DatasetIndex> data = UntruncatedFrames();
  long long frames = 0;
  for (const auto& d : data) frames += static_cast<long long>(d.frames.size());
  ASSERT_EQ(data.size(), 10u) << "every category needs untruncated frames";
  ASSERT_GE(frames, 40);
  AblateOptions o;
  o.infer.heads = ParseHeadSourceSpec("oracle");
  o.sweeps = false;
  o.strategies = {Strategy::kDisplacement, Strategy::kHeatmap, Strategy::kDistance, Strategy::kDispHeatmap};
  o.threads = 2;
  std::ostringstream log;
  const AblationResult r = RunAblation(data, o, log);
  ASSERT_EQ(r.table2.size(), 4u);  // Sampling: SamplingRecoversThePoseWithinItsSamplingNoise
  ASSERT_EQ(r.table3.size(), 3u);
  std::vector<const AblationConfigResult*> configs;
  for (const auto& c : r.table2) configs.push_back(&c);
  for (const auto& c : r.table3) configs.push_back(&c);
  for (const AblationConfigResult* c : configs) {
    ASSERT_EQ(c->categories.size(), 10u);
    const bool exact = c->strategy == Strategy::kDisplacement;
    const bool lifting = c->dims == DimsSource::kLifting;
    for (size_t i = 0; i < c->categories.size(); ++i) {
      const std::string& cat = c->categories[i];
      SCOPED_TRACE(StrategyName(c->strategy) + " / " + DimsSourceName(c->dims) + " / " + cat);
      const AblationMetrics& m = c->per_category[i];
      EXPECT_GT(m.gt, 0);
      EXPECT_EQ(m.evaluated, m.gt) << "oracle heads make one detection per target";
      EXPECT_EQ(m.pose_failed, 0);
      EXPECT_EQ(m.Get(M::kRecall), 1.0);
      EXPECT_EQ(m.Get(M::kApIou50), 1.0);
      EXPECT_EQ(m.Get(M::kApElevation10), 1.0);
      // Lifting of a box with a square cross-section (bottle, cup: x = z) has no
      // preferred yaw: the symmetric sweep's best IoU is then decided by rounding
      // among quarter turns (docs/ablation.md), so its azimuth is not tested there.
      const bool square_symmetric = cat == "bottle" || cat == "cup";
      if (!(lifting && square_symmetric)) {
        EXPECT_EQ(m.Get(M::kApAzimuth15), 1.0);
      }
      ASSERT_TRUE(m.Get(M::kMeanIou).has_value());
      EXPECT_GE(*m.Get(M::kMeanIou), exact ? 0.9999 : 0.98);
      ASSERT_TRUE(m.Get(M::kMeanError2d).has_value());
      // Normalised units: 1e-5 = 0.008 px on 800 rows (float32); 1e-3 = 0.8 px
      // (one corner off by up to a cell, see above, averaged over corners and detections).
      EXPECT_LE(*m.Get(M::kMeanError2d), exact ? 1e-5 : 1e-3);
      ASSERT_TRUE(m.Get(M::kMeanRelDimsError).has_value());
      if (c->dims == DimsSource::kGroundTruth) {
        EXPECT_LE(*m.Get(M::kMeanRelDimsError), 1e-12);  // the GT's own relative dims (rounding only)
      } else if (lifting) {
        EXPECT_LE(*m.Get(M::kMeanRelDimsError), 0.02);  // the box lifted from the fused keypoints
      } else {
        EXPECT_LE(*m.Get(M::kMeanRelDimsError), 1e-6);  // the scale head, float32
      }
    }
  }
}

// Pose of every detection against its ground-truth target (oracle heads, all
// frames of the suite).
struct PoseErrors {
  int detections = 0;
  int solved = 0;
  int compared = 0;
  int exact = 0;  // rotation <= 0.01 deg, translation and keypoints within 1e-4 relative
  double max_rotation_deg = 0.0;
  double max_translation_rel = 0.0;  // |t - t_gt| / |t_gt|
  double max_dims_rel = 0.0;
  double max_keypoint_rel = 0.0;  // max over the 9 keypoints of |k - k_gt| / (GT centre depth)
  std::string worst;              // where the largest rotation error is
  std::map<std::string, int> failures;
  // Predictions with the detections outside `within` (rotation, translation) removed.
  std::vector<FramePrediction> kept;
  int dropped = 0;
};

PoseErrors OraclePoseErrors(Strategy s, bool untruncated_only, double within_rotation_deg = 1e9,
                            double within_translation_rel = 1e9) {
  InferOptions io;
  io.heads = ParseHeadSourceSpec("oracle");
  io.decode.strategy = s;
  io.threads = 2;
  const std::vector<FramePrediction> preds = InferDatasets(Suite(), io);
  PoseErrors e;
  size_t n = 0;
  for (const DatasetIndex& ds : Suite()) {
    for (long long i : ds.frames) {
      const FramePrediction& fp = preds[n++];
      FramePrediction kept = fp;
      kept.objects.clear();
      const FrameAnnotation gt = ds.ReadFrame(i);
      for (const PredictedObject& p : fp.objects) {
        const ObjectAnnotation* t = NearestTarget(gt, p);
        bool all_in = t != nullptr;
        for (int k = 1; t != nullptr && k < kNumKeypoints; ++k)
          all_in = all_in && t->keypoint_flags[k].in_image;
        if (t == nullptr || (untruncated_only && !all_in)) {
          kept.objects.push_back(p);
          continue;
        }
        ++e.detections;
        if (!p.PoseOk()) {
          ++e.failures[PoseStatusName(p.pose_status)];
          ++e.dropped;
          continue;
        }
        ++e.solved;
        if (!p.scale_ok) {
          ++e.failures["scale"];
          ++e.dropped;
          continue;
        }
        ++e.compared;
        const double rot =
            RotationAngle(p.cam_from_object.rotation, t->cam_from_object.rotation) * 180 / M_PI;
        const double trans = (p.cam_from_object.translation - t->cam_from_object.translation).norm() /
                             t->cam_from_object.translation.norm();
        double kp = 0.0;
        for (int k = 0; k < kNumKeypoints; ++k) {
          kp = std::max(kp,
                        (p.kps_3d_cam[k] - t->keypoints_3d[k]).norm() / t->cam_from_object.translation.z());
        }
        const double dims = ((p.dims - t->dims).cwiseAbs().array() / t->dims.array()).maxCoeff();
        if (rot > e.max_rotation_deg) {
          std::ostringstream w;
          w << ds.manifest.scene << " frame " << i << ": rotation " << rot << " deg, reprojection "
            << p.reprojection_error_px << " px RMS, dims " << t->dims.transpose() << " m at depth "
            << t->cam_from_object.translation.z() << " m";
          e.worst = w.str();
        }
        e.max_rotation_deg = std::max(e.max_rotation_deg, rot);
        e.max_translation_rel = std::max(e.max_translation_rel, trans);
        e.max_keypoint_rel = std::max(e.max_keypoint_rel, kp);
        e.max_dims_rel = std::max(e.max_dims_rel, dims);
        if (rot <= 0.01 && trans <= 1e-4 && kp <= 1e-4) ++e.exact;
        if (rot <= within_rotation_deg && trans <= within_translation_rel) {
          kept.objects.push_back(p);
        } else {
          ++e.dropped;
        }
      }
      e.kept.push_back(std::move(kept));
    }
  }
  return e;
}

TEST(AblateOracle, DisplacementRecoversTheGroundTruthPoseExactly) {
  // Every detection of the suite, truncated objects included (the displacement
  // head extrapolates the corners outside the image).
  const PoseErrors e = OraclePoseErrors(Strategy::kDisplacement, false);
  EXPECT_GE(e.detections, 80);
  EXPECT_EQ(e.compared, e.detections);
  EXPECT_EQ(e.exact, e.detections) << e.worst;
  EXPECT_LE(e.max_rotation_deg, 0.01) << e.worst;
  EXPECT_LE(e.max_translation_rel, 1e-4) << e.worst;
  EXPECT_LE(e.max_dims_rel, 1e-4) << e.worst;
  EXPECT_LE(e.max_keypoint_rel, 1e-4) << e.worst;
}

TEST(AblateOracle, HeatmapBasedStrategiesRecoverThePoseUpToTheSharedOffset) {
  // Distance and Disp.+Heatmap on every detection (they fall back to the
  // displacement points where a corner has no peak); Heatmap where every corner
  // has a peak (on truncated objects the corners outside the image have none:
  // Heatmap drops them or takes another object's peak, which is its rule).
  for (Strategy s : {Strategy::kDistance, Strategy::kDispHeatmap, Strategy::kHeatmap}) {
    SCOPED_TRACE(StrategyName(s));
    const PoseErrors e = OraclePoseErrors(s, s == Strategy::kHeatmap);
    EXPECT_GE(e.detections, s == Strategy::kHeatmap ? 40 : 80);
    EXPECT_EQ(e.compared, e.detections);
    // Most are exact; the others carry a neighbouring corner's sub-cell offset
    // (at most one cell on one or two corners): sub-degree, sub-percent errors.
    EXPECT_GE(e.exact, e.detections * 9 / 10) << e.worst;
    EXPECT_LE(e.max_rotation_deg, 1.0) << e.worst;
    EXPECT_LE(e.max_translation_rel, 0.005) << e.worst;
    EXPECT_LE(e.max_keypoint_rel, 0.005) << e.worst;
  }
  EXPECT_GT(OraclePoseErrors(Strategy::kHeatmap, false).detections,
            OraclePoseErrors(Strategy::kHeatmap, true).detections);
}

TEST(AblateOracle, SamplingRecoversThePoseWithinItsSamplingNoise) {
  // Sampling draws 20 points per vertex, half from N(heatmap peak, s_h^2) with
  // s_h the peak's own spread (the oracle Gaussian's sigma = (2r+1)/6, 1-4
  // cells = 6-25 px here), half from N(displacement point, s_d^2). The
  // per-vertex mean is then off by about s_h / (2 sqrt(10)), a few pixels on
  // objects of 100-400 px: rotation errors of a few degrees and centimetre
  // translations. Tolerance: 12 degrees, 10% of the distance.
  const double kRotationDeg = 12.0, kTranslationRel = 0.1;
  const PoseErrors e = OraclePoseErrors(Strategy::kSampling, false, kRotationDeg, kTranslationRel);
  EXPECT_GE(e.detections, 80);
  // Known failure (docs/ablation.md, reported to the pose module): on these
  // noisy 160-point sets OpenCV's ITERATIVE PnP, started from its DLT, sometimes
  // converges behind the camera (a counted failure) or to a wrong local minimum
  // (a thin book flipped by 177 degrees at 38 px RMS): about 5% of detections.
  EXPECT_LE(e.dropped, e.detections / 10) << e.worst;
  // Every other detection is within the sampling noise, and with the failures
  // left out every category is at its ideal AP.
  Evaluator ev(EvalOptions::ForProtocol(Protocol::kCenterPose));
  size_t n = 0;
  for (const DatasetIndex& ds : Suite()) {
    for (long long i : ds.frames) ev.AddFrame(ds.ReadFrame(i), e.kept[n++]);
  }
  const EvalReport report = ev.Finish();
  ASSERT_EQ(report.categories.size(), 10u);
  for (const CategoryReport& c : report.categories) {
    SCOPED_TRACE(c.category);
    if (c.predictions.evaluated == 0) continue;
    EXPECT_EQ(c.ApIou50(), static_cast<double>(c.predictions.matched) / c.gt_denominator);
    EXPECT_LE(*c.MeanError2d(), 0.01);
    EXPECT_GE(*c.metrics[kMetricIou].mean, 0.8);
  }
}

// ---------------------------------------------------------------------------
// One test per synthetic-network error term (base: synthetic:typical).

TEST(AblateTerms, DisplacementNoiseLowersDisplacementApMoreThanHeatmap) {
  const AblationResult r = RunGrid(SweepOnly("disp_sigma", {0.0, 0.12}, SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;  // [level][displacement, heatmap]
  const double drop_disp = Value(runs[0][0], M::kApIou50) - Value(runs[1][0], M::kApIou50);
  const double drop_heat = Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50);
  EXPECT_GT(drop_disp, 0.3);
  EXPECT_GT(drop_disp, drop_heat + 0.25);
  EXPECT_GT(Value(runs[1][0], M::kMeanError2d), Value(runs[0][0], M::kMeanError2d) + 0.015);
}

TEST(AblateTerms, VertexPositionNoiseLowersHeatmapApAndLeavesDisplacementUnchanged) {
  const AblationResult r = RunGrid(SweepOnly("vertex_sigma", {0.0, 3.0}, SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  EXPECT_GT(Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50), 0.15);
  EXPECT_GT(Value(runs[1][1], M::kMeanError2d), Value(runs[0][1], M::kMeanError2d) + 0.01);
}

TEST(AblateTerms, VertexPeakDropoutLowersHeatmapApAndNotDisplacement) {
  const AblationResult r = RunGrid(SweepOnly("missing_base", {0.0, 0.8}, SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  EXPECT_GT(Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50), 0.4);
  EXPECT_LT(Value(runs[1][1], M::kRecall), Value(runs[0][1], M::kRecall) - 0.3);  // too few points for PnP
}

TEST(AblateTerms, RelativeDimsErrorHurtsPredictedDimsOnly) {
  const AblationResult r = RunGrid(SweepOnly("dims_sigma", {0.0, 0.4}, SweepSeries::kDims));
  const auto& sw = r.sweeps.at(0);
  ASSERT_EQ(sw.series, (std::vector<std::string>{"lifting", "predicted", "gt"}));
  const auto& runs = sw.runs;
  // Predicted dims: the rel-dims error rises, AP falls.
  EXPECT_GT(Value(runs[1][1], M::kMeanRelDimsError), Value(runs[0][1], M::kMeanRelDimsError) + 0.5);
  EXPECT_GT(Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50), 0.3);
  // Ground-truth dims and keypoint lifting do not read the scale head.
  ExpectSameMetrics(runs[0][2], runs[1][2], "gt dims");
  ExpectSameMetrics(runs[0][0], runs[1][0], "lifting");
  EXPECT_LE(Value(runs[1][2], M::kMeanRelDimsError), 1e-12);
}

TEST(AblateTerms, FalsePositivesLowerAp) {
  // Strict protocol: a false positive is a false positive (under centerpose a
  // duplicate near a true object can count as a true positive, docs/reference.md#matching).
  AblateOptions o = SweepOnly("fp_rate", {0.0, 4.0}, SweepSeries::kBase);
  o.eval = EvalOptions::ForProtocol(Protocol::kStrict);
  const AblationResult r = RunGrid(o);
  const auto& runs = r.sweeps.at(0).runs;
  EXPECT_GT(runs[1][0].mean.evaluated, runs[0][0].mean.evaluated + 100);
  // They rank mostly below the true detections (peak heights U(0.2, 0.7) vs
  // ~0.75), so AP falls by a few hundredths: 0.048-0.093 on data seeds 3, 5, 7, 11.
  EXPECT_GT(Value(runs[0][0], M::kApIou50) - Value(runs[1][0], M::kApIou50), 0.025);
  // Under centerpose too, the mean IoU of matched predictions falls as false
  // positives are matched to the nearest GT.
  AblateOptions c = SweepOnly("fp_rate", {0.0, 4.0}, SweepSeries::kBase);
  const AblationResult rc = RunGrid(c);
  EXPECT_LT(Value(rc.sweeps[0].runs[1][0], M::kMeanIou), Value(rc.sweeps[0].runs[0][0], M::kMeanIou) - 0.15);
}

TEST(AblateTerms, CentreMissesLowerRecall) {
  const AblationResult r = RunGrid(SweepOnly("miss_base", {0.0, 0.5}, SweepSeries::kBase));
  const auto& runs = r.sweeps.at(0).runs;
  // P(miss) rises from the typical occlusion/truncation/smallness terms alone to
  // at least 0.5: recall falls by about half of the detected fraction.
  EXPECT_LT(Value(runs[1][0], M::kRecall), Value(runs[0][0], M::kRecall) - 0.3);
  EXPECT_LT(Value(runs[1][0], M::kApIou50), Value(runs[0][0], M::kApIou50) - 0.25);
}

TEST(AblateTerms, ConfidenceScatterDropsDetectionsBelowTheKeepThreshold) {
  const AblationResult r = RunGrid(SweepOnly("score_sigma", {0.0, 0.5}, SweepSeries::kBase));
  const auto& runs = r.sweeps.at(0).runs;
  // Peak heights N(0.75 - 0.3 (1 - v), 0.5): about 20% fall to <= 0.3 and are not kept.
  EXPECT_LT(Value(runs[1][0], M::kRecall), Value(runs[0][0], M::kRecall) - 0.08);
  EXPECT_LT(runs[1][0].mean.evaluated, runs[0][0].mean.evaluated);
}

TEST(AblateTerms, CentreErrorMovesDisplacementKeypointsNotHeatmapPeaks) {
  const AblationResult r = RunGrid(SweepOnly("center_sigma", {0.0, 3.0}, SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  const double drop_disp = Value(runs[0][0], M::kApIou50) - Value(runs[1][0], M::kApIou50);
  const double drop_heat = Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50);
  EXPECT_GT(drop_disp, 0.15);
  EXPECT_GT(drop_disp, drop_heat + 0.15);
}

TEST(AblateTerms, BoxSizeErrorReachesThePoseOnlyThroughTheBoxTests) {
  const AblationResult r = RunGrid(SweepOnly("wh_sigma", {0.0, 0.8}, SweepSeries::kStrategies,
                                             {Strategy::kDisplacement, Strategy::kDistance}));
  const auto& runs = r.sweeps.at(0).runs;
  // Displacement ignores the box except through soft-NMS between nearby boxes.
  EXPECT_NEAR(Value(runs[0][0], M::kApIou50), Value(runs[1][0], M::kApIou50), 0.03);
  // Distance's rule 6 tests the heatmap point against the box: the points it
  // picks change. Counted on the decoded detections of every frame.
  auto distance_fallbacks = [&](double wh_sigma) {
    SyntheticNetworkOptions s = SyntheticPreset("typical");
    s.wh_sigma = wh_sigma;
    const SyntheticNetwork net(s);
    DecodeOptions d;
    d.strategy = Strategy::kDistance;
    Decoder decoder(d);
    HeadSourceOptions h;
    long long fallbacks = 0, points = 0;
    for (const DatasetIndex& ds : Suite()) {
      for (long long i : ds.frames) {
        const FrameAnnotation gt = ds.ReadFrame(i);
        const DecodeResult res =
            decoder.Decode(net.Run(gt, h.TransformFor(gt.intrinsics.width, gt.intrinsics.height)), i);
        for (const Detection& det : res.detections) {
          for (int j = 0; j < kNumVertices; ++j) {
            ++points;
            fallbacks += det.kps[j] == det.kps_displacement_mean[j] ? 1 : 0;
          }
        }
      }
    }
    return std::make_pair(fallbacks, points);
  };
  const auto [f0, n0] = distance_fallbacks(0.0);
  const auto [f1, n1] = distance_fallbacks(0.8);
  ASSERT_GT(n0, 500);
  // A box shrunk by exp(0.8 N) puts most heatmap points outside it: many more fallbacks.
  EXPECT_GT(static_cast<double>(f1) / n1, static_cast<double>(f0) / n0 + 0.1);
}

TEST(AblateTerms, YawFlipsBreakTheAzimuthNotTheElevation) {
  const AblationResult r = RunGrid(SweepOnly("yaw_flip", {0.0, 1.0}, SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  const double az_drop = Value(runs[0][0], M::kApAzimuth15) - Value(runs[1][0], M::kApAzimuth15);
  const double el_drop = Value(runs[0][0], M::kApElevation10) - Value(runs[1][0], M::kApElevation10);
  EXPECT_GT(az_drop, 0.1);
  EXPECT_GT(az_drop, el_drop + 0.08);
}

TEST(AblateTerms, BackgroundNoiseMattersOnlyAboveTheVertexThreshold) {
  const AblationResult r =
      RunGrid(SweepOnly("heatmap_noise", {0.0, 0.09, 0.3}, SweepSeries::kStrategies,
                        {Strategy::kDisplacement, Strategy::kHeatmap, Strategy::kDispHeatmap}));
  const auto& runs = r.sweeps.at(0).runs;
  // Below the 0.1 vertex threshold and the 0.3 keep threshold nothing changes.
  for (size_t s = 0; s < 3; ++s)
    ExpectSameMetrics(runs[0][s], runs[1][s], "noise 0.09 series " + std::to_string(s));
  // At 0.3 spurious vertex peaks (up to 0.3 > 0.1) attract the Heatmap points:
  // its keypoints and poses get worse. (Its AP need not fall: a noise peak also
  // replaces a missing corner, so PnP runs more often; recall can even rise.)
  // Displacement does not read the vertex heatmaps and is untouched.
  ExpectSameMetrics(runs[0][0], runs[2][0], "displacement at 0.3");
  EXPECT_GT(Value(runs[2][1], M::kMeanError2d), Value(runs[0][1], M::kMeanError2d) + 0.02);
  EXPECT_LT(Value(runs[2][1], M::kMeanIou), Value(runs[0][1], M::kMeanIou) - 0.03);
}

// The vertex-heatmap sub-terms that act through the simulator's exact corner
// flags, the thin-axis power of the dims error, and outside-image peaks
// (docs/synthetic-network.md). They are not default sweeps: ParseSweepSpec
// makes them (series = strategies unless set). Measured values quoted below
// are means over categories on data seeds 3 / 5 / 7 / 11 (docs/ablation.md).
AblateOptions TermSweep(const std::string& text, SweepSeries series,
                        std::vector<Strategy> strategies = {Strategy::kDisplacement, Strategy::kHeatmap,
                                                            Strategy::kDispHeatmap}) {
  AblateOptions o;
  o.infer.heads = ParseHeadSourceSpec("synthetic:typical");
  o.table2 = o.table3 = false;
  o.strategies = std::move(strategies);
  SweepSpec s = ParseSweepSpec(text);
  s.series = series;
  o.sweep_specs = {s};
  o.threads = 2;
  return o;
}

TEST(AblateTerms, SelfOccludedCornerDropoutLowersHeatmapApAndDispHeatmapFallsBack) {
  const AblationResult r = RunGrid(TermSweep("missing_self_occluded=0,1", SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;  // [level][displacement, heatmap, disp_heatmap]
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  // Every corner hidden by the object itself loses its peak: Heatmap has fewer
  // (often too few) points; AP drop 0.19 / 0.08 / 0.09 / 0.05. Disp.+Heatmap
  // keeps the displacement points: -0.02 .. 0.02.
  const double drop_heat = Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50);
  const double drop_fused = Value(runs[0][2], M::kApIou50) - Value(runs[1][2], M::kApIou50);
  EXPECT_GT(drop_heat, 0.03);
  EXPECT_GT(drop_heat, drop_fused + 0.03);
}

TEST(AblateTerms, UnsupportedCornersWithoutPeaksBreakHeatmapNotTheFusion) {
  const AblationResult r = RunGrid(TermSweep("missing_unsupported=0,1", SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  // Corners not on the object's surface (most corners of bikes, bottles, cups,
  // mugs, chairs, shoes) lose their peaks: Heatmap's AP falls from ~0.95 to
  // ~0.15 (drop 0.78-0.85); Disp.+Heatmap falls by 0-0.04.
  EXPECT_GT(Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50), 0.5);
  EXPECT_LT(Value(runs[1][1], M::kRecall), Value(runs[0][1], M::kRecall) - 0.4);
  EXPECT_LT(Value(runs[0][2], M::kApIou50) - Value(runs[1][2], M::kApIou50), 0.1);
}

TEST(AblateTerms, WeakFlaggedPeaksFallBelowTheVertexThreshold) {
  const AblationResult r = RunGrid(TermSweep("weak_factor=0.1,1", SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;  // level 0: weak_factor 0.1, level 1: 1
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  // Flagged corners that keep a peak get height 0.7 x 0.1 < 0.1, the decoder's
  // vertex threshold: as if missing. Heatmap AP 0.10-0.16 at 0.1 vs 0.81-0.86 at 1.
  EXPECT_GT(Value(runs[1][1], M::kApIou50) - Value(runs[0][1], M::kApIou50), 0.5);
}

TEST(AblateTerms, ThinAxisPowerRaisesThePredictedDimsError) {
  const AblationResult r = RunGrid(TermSweep("dims_thin_power=0,2", SweepSeries::kDims));
  const auto& sw = r.sweeps.at(0);
  ASSERT_EQ(sw.series, (std::vector<std::string>{"lifting", "predicted", "gt"}));
  const auto& runs = sw.runs;
  // Power 2: the log-std along an axis 3x thinner than the largest is 9x (capped
  // at 4x) dims_sigma: rel-dims error 0.22 -> 0.48 (seed 3), AP drop 0.19-0.22.
  EXPECT_GT(Value(runs[1][1], M::kMeanRelDimsError), Value(runs[0][1], M::kMeanRelDimsError) + 0.1);
  EXPECT_GT(Value(runs[0][1], M::kApIou50) - Value(runs[1][1], M::kApIou50), 0.1);
  ExpectSameMetrics(runs[0][0], runs[1][0], "lifting");
  ExpectSameMetrics(runs[0][2], runs[1][2], "gt dims");
}

TEST(AblateTerms, OutsideImagePeaksGiveHeatmapPointsForTruncatedObjects) {
  const AblationResult r = RunGrid(TermSweep("outside_peak=0,1", SweepSeries::kStrategies));
  const auto& runs = r.sweeps.at(0).runs;
  ExpectSameMetrics(runs[0][0], runs[1][0], "displacement");
  // Corners outside the image but inside the letterbox grid get weak peaks
  // (height 0.7 x 0.6 > 0.1): the Heatmap strategy has a point there instead
  // of none. Counted on the decoded detections of every frame. (Its AP moves
  // by -0.007 .. +0.066 on data seeds 3, 5, 7, 11: few corners are in the
  // border, and a weak peak can also attract another vertex, so the AP is not
  // tested.)
  auto heatmap_points = [&](double outside_peak) {
    SyntheticNetworkOptions s = SyntheticPreset("typical");
    s.outside_peak = outside_peak;
    const SyntheticNetwork net(s);
    DecodeOptions d;
    d.strategy = Strategy::kHeatmap;
    Decoder decoder(d);
    HeadSourceOptions h;
    long long points = 0;
    for (const DatasetIndex& ds : Suite()) {
      for (long long i : ds.frames) {
        const FrameAnnotation gt = ds.ReadFrame(i);
        const DecodeResult res =
            decoder.Decode(net.Run(gt, h.TransformFor(gt.intrinsics.width, gt.intrinsics.height)), i);
        for (const Detection& det : res.detections) points += static_cast<long long>(det.points.size());
      }
    }
    return points;
  };
  const long long without = heatmap_points(0.0), with = heatmap_points(1.0);
  ASSERT_GT(without, 500);
  EXPECT_GT(with, without) << "no corner of the suite got an outside-image peak";
}

// A table holding an AP above 1 (duplicates under nearest matching) says why.
TEST(AblateTables, ApAboveOneIsExplainedInTheTableNote) {
  AblationResult r;
  r.protocol_line = "Protocol centerpose";
  r.categories = {"mug"};
  AblationConfigResult c;
  c.categories = {"mug"};
  AblationMetrics m;
  m.values[static_cast<size_t>(M::kApIou50)] = 0.9;
  m.values[static_cast<size_t>(M::kApElevation10)] = 1.0;
  c.per_category = {m};
  c.mean = m;
  r.table2 = {c};
  r.base = c;
  EXPECT_EQ(AblationToMarkdown(r).find("exceed 1"), std::string::npos);
  r.table2[0].per_category[0].values[static_cast<size_t>(M::kApElevation10)] = 1.05;
  const std::string md = AblationToMarkdown(r);
  EXPECT_NE(md.find("Some AP values exceed 1"), std::string::npos) << md;
}

// ---------------------------------------------------------------------------
// Tables, options, files.

TEST(AblateTables, Table3ColumnsAreBookLaptopOthersMean) {
  AblationConfigResult r;
  auto with_ap = [](std::optional<double> v) {
    AblationMetrics m;
    m.values[static_cast<size_t>(M::kApIou50)] = v;
    return m;
  };
  r.categories = {"book", "bottle", "laptop", "mug", "shoe"};
  r.per_category = {with_ap(0.2), with_ap(0.5), with_ap(0.4), with_ap(std::nullopt), with_ap(0.8)};
  const auto cols = Table3Columns(r, M::kApIou50);
  EXPECT_EQ(cols[0], 0.2);
  EXPECT_EQ(cols[1], 0.4);
  EXPECT_DOUBLE_EQ(*cols[2], (0.5 + 0.8) / 2);              // others: bottle, shoe (mug undefined)
  EXPECT_DOUBLE_EQ(*cols[3], (0.2 + 0.5 + 0.4 + 0.8) / 4);  // mean of the defined ones
  r.categories = {"mug"};
  r.per_category = {with_ap(0.7)};
  const auto only = Table3Columns(r, M::kApIou50);
  EXPECT_FALSE(only[0].has_value());
  EXPECT_FALSE(only[1].has_value());
  EXPECT_EQ(only[2], 0.7);
}

TEST(AblateTables, Table3FromTheRunMatchesItsPerCategoryValues) {
  AblateOptions o;
  o.infer.heads = ParseHeadSourceSpec("synthetic:typical");
  o.table2 = false;
  o.sweeps = false;
  o.threads = 2;
  const AblationResult r = RunGrid(o);
  ASSERT_EQ(r.table3.size(), 3u);
  for (const auto& c : r.table3) {
    std::vector<double> others;
    for (size_t i = 0; i < c.categories.size(); ++i) {
      if (c.categories[i] != "book" && c.categories[i] != "laptop") {
        others.push_back(*c.per_category[i].Get(M::kApIou50));
      }
    }
    double sum = 0;
    for (double v : others) sum += v;
    EXPECT_NEAR(*Table3Columns(c, M::kApIou50)[2], sum / others.size(), 1e-12);
    EXPECT_EQ(Table3Columns(c, M::kApIou50)[0], c.Category("book")->Get(M::kApIou50));
    // The paper's mean column is the report's mean row.
    EXPECT_NEAR(*Table3Columns(c, M::kApIou50)[3], *c.mean.Get(M::kApIou50), 1e-12);
  }
  // The predicted-dims row is the base configuration (computed once).
  ExpectSameMetrics(r.table3[1], r.base, "predicted = base");
}

TEST(AblateOptionsCheck, BadOptionsNameTheOption) {
  auto message = [](const AblateOptions& o) {
    try {
      o.Check();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  AblateOptions o;
  o.strategies.clear();
  EXPECT_NE(message(o).find("--strategies"), std::string::npos);
  o = AblateOptions();
  o.strategies = {Strategy::kHeatmap, Strategy::kHeatmap};
  EXPECT_NE(message(o).find("twice"), std::string::npos);
  o = AblateOptions();
  o.table2 = o.table3 = o.sweeps = false;
  EXPECT_NE(message(o).find("--grids"), std::string::npos);
  o = AblateOptions();
  o.frames = -1;
  EXPECT_NE(message(o).find("--frames"), std::string::npos);
  EXPECT_EQ(message(AblateOptions()), "");
}

TEST(AblateOptionsCheck, SweepSpecParsing) {
  const SweepSpec s = ParseSweepSpec("disp_sigma=0,0.05,0.1");
  EXPECT_EQ(s.term, "disp_sigma");
  EXPECT_EQ(s.levels, (std::vector<double>{0, 0.05, 0.1}));
  EXPECT_EQ(s.series, SweepSeries::kStrategies);  // from the default sweep
  EXPECT_EQ(ParseSweepSpec("dims_sigma=0,1").series, SweepSeries::kDims);
  EXPECT_EQ(ParseSweepSpec("min_overlap=0.5,0.9").term, "min_overlap");  // not a default sweep: allowed
  for (const char* bad : {"disp_sigma", "=1,2", "nokey=1,2", "seed=1,2", "disp_sigma=0.1",
                          "disp_sigma=0.1,0.05", "disp_sigma=0,x", "disp_sigma=0,,1"}) {
    EXPECT_THROW(ParseSweepSpec(bad), InputError) << bad;
  }
  // A level outside the key's range is refused when the ablation plans it.
  AblateOptions o = SweepOnly("disp_sigma", {0.0, 2.0}, SweepSeries::kBase);
  EXPECT_THROW(RunGrid(o), InputError);
}

TEST(AblateOptionsCheck, NpyHeadsRunTheGridsAndSkipTheSweepsWithANote) {
  // Heads saved as .npy (what a user's network writes): here the oracle's, dumped
  // by the inference stage, for 2 frames of 3 datasets.
  std::vector<DatasetIndex> subset;
  for (const DatasetIndex& ds : Suite()) {
    if (ds.manifest.category != "book" && ds.manifest.category != "chair" && ds.manifest.category != "mug")
      continue;
    DatasetIndex d = ds;
    d.frames.resize(2);
    subset.push_back(d);
  }
  ASSERT_EQ(subset.size(), 3u);
  const fs::path heads = testing::TestTempDir() / "heads";
  InferOptions dump;
  dump.heads = ParseHeadSourceSpec("oracle");
  dump.dump_heads = heads;
  InferDatasets(subset, dump);
  AblateOptions o;
  o.infer.heads = ParseHeadSourceSpec("npy:" + heads.string());
  o.table3 = false;
  o.sweep_specs = {*FindDefaultSweep("disp_sigma")};
  std::ostringstream log;
  const AblationResult npy = RunAblation(subset, o, log);
  EXPECT_TRUE(npy.sweeps.empty());
  EXPECT_NE(npy.sweeps_note.find("no sweep was run"), std::string::npos) << npy.sweeps_note;
  EXPECT_NE(AblationToMarkdown(npy).find(npy.sweeps_note), std::string::npos);
  o.infer.heads = ParseHeadSourceSpec("oracle");
  o.sweeps = false;
  const AblationResult oracle = RunAblation(subset, o, log);
  ASSERT_EQ(npy.table2.size(), 5u);
  for (size_t i = 0; i < 5; ++i) ExpectSameMetrics(npy.table2[i], oracle.table2[i], "npy = oracle");
}

// Same options, same bytes, whatever the thread count.
TEST(AblateJob, SameBytesForAnyThreadCount) {
  const fs::path dir = testing::TestTempDir();
  auto run = [&](int threads, const std::string& name) {
    AblateOptions o;
    o.infer.heads = ParseHeadSourceSpec("synthetic:typical");
    o.out = dir / name;
    o.data = testing::AllCategoriesSuite();
    o.categories = {"bottle", "book", "mug"};
    o.frames = 4;
    o.sweep_specs = {ParseSweepSpec("disp_sigma=0,0.1"), ParseSweepSpec("dims_sigma=0,0.3")};
    o.threads = threads;
    o.progress = sim::ProgressMode::kNone;
    std::ostringstream log;
    RunAblateJob(o, log);
    return o.out;
  };
  const fs::path a = run(1, "a");
  const fs::path b = run(2, "b");
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), a).string());
  }
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files,
            (std::vector<std::string>{".cpsim-output.json", "ablate.json", "ablation.json", "ablation.md",
                                      "plots/sweep_dims_sigma.png", "plots/sweep_disp_sigma.png",
                                      "report/index.html", "report/report.csv", "report/report.json",
                                      "report/report.md", "sweeps.csv", "table2.csv", "table3.csv"}));
  for (const auto& f : files) EXPECT_EQ(ReadFileBytes(a / f), ReadFileBytes(b / f)) << f;
  // Every table states protocol, heads, seed and frames.
  const std::string md = ReadFileBytes(a / "ablation.md");
  const std::string seed = "data seed " + std::to_string(Suite().front().manifest.seed);
  for (const std::string& s : {std::string("Protocol centerpose"), std::string("heads synthetic:typical"),
                               std::string("head seed 0"), seed, std::string("4 frames per category")}) {
    EXPECT_NE(md.find(s), std::string::npos) << s;
  }
  const std::string csv = ReadFileBytes(a / "table2.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')).substr(0, 40), "protocol,heads,overrides,head_seed,data,");
  EXPECT_NE(csv.find("centerpose,synthetic:typical,,0,\"" + seed + ", 4 frames per category"),
            std::string::npos);
}

// The command: tables and plots written; bad options are one line, exit 2, no output left.
int CpsimExit(const std::string& args, std::string* out, std::string* err) {
  const fs::path dir = testing::TestTempDir() / "io";
  fs::create_directories(dir);
  const int status = std::system((std::string(CPSIM_BINARY_DIR) + "/cpsim " + args + " >" +
                                  (dir / "out").string() + " 2>" + (dir / "err").string())
                                     .c_str());
  *out = ReadFileBytes(dir / "out");
  *err = ReadFileBytes(dir / "err");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(AblateCommand, WritesTablesAndRefusesBadOptions) {
  const fs::path dir = testing::TestTempDir();
  const std::string data = testing::AllCategoriesSuite().string();
  std::string out, err;
  ASSERT_EQ(CpsimExit("ablate --data " + data +
                          " --categories mug,book --frames 2 --grids table2,sweeps --sweep-terms "
                          "none --sweep disp_sigma=0,0.1 --out " +
                          (dir / "ok").string() + " --threads 2",
                      &out, &err),
            0)
      << err;
  for (const char* f : {"ablation.md", "ablation.json", "table2.csv", "table3.csv", "sweeps.csv",
                        "plots/sweep_disp_sigma.png", "report/index.html", "report/report.json"}) {
    EXPECT_TRUE(fs::exists(dir / "ok" / f)) << f;
  }
  EXPECT_NE(out.find("## Table II: decoding strategies"), std::string::npos) << out;
  EXPECT_EQ(out.find("## Table III"), std::string::npos) << "table3 was not asked for";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"--sweep nosuchkey=0,1", "nosuchkey"}, {"--sweep disp_sigma=0,5", "disp_sigma"},  // outside [0, 1]
      {"--grids table4", "table4"},           {"--strategies nearest", "nearest"},
      {"--sweep-terms disp", "disp"},         {"--categories teapot", "teapot"},
  };
  for (const auto& [args, mention] : bad) {
    const fs::path o = dir / "bad";
    const int code = CpsimExit("ablate --data " + data + " " + args + " --out " + o.string(), &out, &err);
    EXPECT_EQ(code, 2) << args;
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << args << ": " << err;
    EXPECT_NE(err.find(mention), std::string::npos) << args << ": " << err;
    EXPECT_FALSE(fs::exists(o)) << args << " left output behind";
  }
}

}  // namespace
}  // namespace cpsim::cli
