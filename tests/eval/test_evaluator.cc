// The Evaluator and ComputeReport (pipeline/eval/evaluator.h): protocols,
// hand-computed AP, counting of failures, symmetric categories, degenerate
// inputs, record merging, determinism and the report writers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "pipeline/core/error.h"
#include "pipeline/eval/evaluate_stored.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/iou3d.h"
#include "pipeline/eval/report_io.h"
#include "tests/eval/eval_test_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeFramePrediction;
using testing::MakeGt;
using testing::MakePrediction;
using testing::PerfectPrediction;
using testing::UprightPose;

constexpr double kDeg = M_PI / 180.0;
const Vec3 kBookDims(0.2, 0.05, 0.3);

ObjectAnnotation Book(int id, double x, double vis = 0.8) {
  return MakeGt("book", id, UprightPose(x, 0.05, 1.5, 0.3), kBookDims, vis);
}

// A matched prediction of `gt` shifted along its own x axis by `fraction` of its
// width: IoU = (1 - f) / (1 + f) (0.25 for f = 0.6).
PredictedObject Shifted(const ObjectAnnotation& gt, double fraction, double score) {
  const Rigid3 pose(
      gt.cam_from_object.rotation,
      gt.cam_from_object.translation + gt.cam_from_object.rotation * Vec3(fraction * gt.dims.x(), 0, 0));
  return MakePrediction(gt.category, score, pose, gt.dims);
}

EvalReport Evaluate(const std::vector<FrameAnnotation>& gts, const std::vector<FramePrediction>& preds,
                    const EvalOptions& options) {
  Evaluator ev(options);
  for (size_t i = 0; i < gts.size(); ++i) ev.AddFrame(gts[i], preds[i]);
  return ev.Finish();
}

EvalOptions Protocol(cpsim::Protocol p) { return EvalOptions::ForProtocol(p); }

const CategoryReport& Cat(const EvalReport& r, const std::string& name) {
  for (const auto& c : r.categories) {
    if (c.category == name) return c;
  }
  ADD_FAILURE() << "no category " << name;
  return r.mean;
}

TEST(Evaluator, PerfectPredictionsScorePerfectly) {
  std::vector<FrameAnnotation> gts;
  std::vector<FramePrediction> preds;
  for (int f = 0; f < 4; ++f) {
    FrameAnnotation g = MakeFrame("s", f, {Book(1, -0.1), Book(2, 0.15)});
    preds.push_back(
        MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), PerfectPrediction(g.objects[1], 0.8)}));
    gts.push_back(g);
  }
  const EvalReport r = Evaluate(gts, preds, EvalOptions());
  ASSERT_EQ(r.categories.size(), 1u);
  const CategoryReport& c = r.categories[0];
  EXPECT_NEAR(*c.ApIou50(), 1.0, 1e-12);
  EXPECT_NEAR(*c.ApAzimuth15(), 1.0, 1e-12);
  EXPECT_NEAR(*c.ApElevation10(), 1.0, 1e-12);
  EXPECT_NEAR(*c.MeanError2d(), 0.0, 1e-12);
  EXPECT_NEAR(*c.metrics[kMetricIou].mean, 1.0, 1e-9);
  EXPECT_NEAR(*c.metrics[kMetricAdd].mean, 0.0, 1e-9);
  EXPECT_EQ(c.predictions.matched, 8);
  EXPECT_EQ(c.gt_denominator, 8);
  EXPECT_EQ(r.frames, 4);
  // The mean row over one category is that category.
  EXPECT_EQ(r.mean.ApIou50(), c.ApIou50());
}

TEST(Evaluator, ObjectronProtocolDependsOnFrameOrderCenterPoseDoesNot) {
  // Frame A: a hit at IoU 0.5 (perfect); frame B: a matched miss (IoU 0.25).
  const FrameAnnotation a = MakeFrame("s", 0, {Book(1, 0.0)});
  const FrameAnnotation b = MakeFrame("s", 1, {Book(1, 0.05)});
  const FramePrediction pa = MakeFramePrediction(a, {PerfectPrediction(a.objects[0], 0.9)});
  const FramePrediction pb = MakeFramePrediction(b, {Shifted(b.objects[0], 0.6, 0.9)});
  const EvalOptions obj = Protocol(Protocol::kObjectron);
  EXPECT_NEAR(*Evaluate({a, b}, {pa, pb}, obj).categories[0].ApIou50(), 0.50, 1e-12);
  EXPECT_NEAR(*Evaluate({b, a}, {pb, pa}, obj).categories[0].ApIou50(), 0.25, 1e-12);
  // CenterPose ranks by confidence: equal confidences tie-break on (dataset,
  // frame index), not on the order frames were given.
  const EvalOptions cp = Protocol(Protocol::kCenterPose);
  const double ab = *Evaluate({a, b}, {pa, pb}, cp).categories[0].ApIou50();
  const double ba = *Evaluate({b, a}, {pb, pa}, cp).categories[0].ApIou50();
  EXPECT_EQ(ab, ba);
  EXPECT_NEAR(ab, 0.5, 1e-12);
  // With the miss more confident, the ranking (not the frame order) gives 0.25.
  FramePrediction pb_high = pb;
  pb_high.objects[0].score = 0.95;
  EXPECT_NEAR(*Evaluate({a, b}, {pa, pb_high}, cp).categories[0].ApIou50(), 0.25, 1e-12);
  EXPECT_NEAR(*Evaluate({b, a}, {pb_high, pa}, cp).categories[0].ApIou50(), 0.25, 1e-12);
  // Objectron ignores confidence.
  EXPECT_NEAR(*Evaluate({a, b}, {pa, pb_high}, obj).categories[0].ApIou50(), 0.50, 1e-12);
}

TEST(Evaluator, CenterPoseApHandComputedWithSorting) {
  // Three frames, one GT each (G = 3). Confidences: miss 0.9, hit 0.7, hit 0.5.
  // Ranked: recall [0, 1/3, 2/3], precision [0, 1/2, 2/3]; monotone precision at
  // the recall steps: 2/3, 2/3 -> AP = 1/3 x 2/3 + 1/3 x 2/3 = 4/9.
  const FrameAnnotation f0 = MakeFrame("s", 0, {Book(1, 0.0)});
  const FrameAnnotation f1 = MakeFrame("s", 1, {Book(1, 0.1)});
  const FrameAnnotation f2 = MakeFrame("s", 2, {Book(1, -0.1)});
  const std::vector<FramePrediction> preds = {
      MakeFramePrediction(f0, {PerfectPrediction(f0.objects[0], 0.5)}),
      MakeFramePrediction(f1, {Shifted(f1.objects[0], 0.6, 0.9)}),
      MakeFramePrediction(f2, {PerfectPrediction(f2.objects[0], 0.7)})};
  const EvalReport r = Evaluate({f0, f1, f2}, preds, EvalOptions());
  EXPECT_NEAR(*r.categories[0].ApIou50(), 4.0 / 9.0, 1e-12);
  // Bin 0 (IoU >= 0): every matched prediction hits: AP 1.
  EXPECT_NEAR(*r.categories[0].ApAt(kMetricIou, 0), 1.0, 1e-12);
  // The shifted prediction's IoU is the analytic (1 - 0.6) / (1 + 0.6).
  EXPECT_NEAR(*r.categories[0].metrics[kMetricIou].mean, (1 + 1 + 0.25) / 3, 1e-9);
}

TEST(Evaluator, StrictCountsDuplicatesAsFalsePositivesCenterPoseDoesNot) {
  const FrameAnnotation g = MakeFrame("s", 0, {Book(1, 0.0)});
  const FramePrediction p =
      MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), PerfectPrediction(g.objects[0], 0.8)});
  const EvalReport cp = Evaluate({g}, {p}, Protocol(Protocol::kCenterPose));
  const EvalReport st = Evaluate({g}, {p}, Protocol(Protocol::kStrict));
  // centerpose: both are true positives, recall reaches 2, AP = 2 (the reference
  // formula; see docs/evaluation.md). strict: TP then FP: AP = 1.
  EXPECT_NEAR(*cp.categories[0].ApIou50(), 2.0, 1e-12);
  EXPECT_EQ(cp.categories[0].predictions.matched, 2);
  EXPECT_EQ(cp.categories[0].predictions.duplicates, 0);
  EXPECT_EQ(cp.categories[0].predictions.shared_gt, 1);  // the second match of the one GT
  EXPECT_EQ(cp.mean.predictions.shared_gt, 1);
  EXPECT_EQ(Evaluate({g}, {p}, Protocol(Protocol::kObjectron)).categories[0].predictions.shared_gt, 1);
  EXPECT_EQ(st.categories[0].predictions.shared_gt, 0);  // strict: a duplicate instead
  EXPECT_NEAR(*st.categories[0].ApIou50(), 1.0, 1e-12);
  EXPECT_EQ(st.categories[0].predictions.matched, 1);
  EXPECT_EQ(st.categories[0].predictions.duplicates, 1);
  // The duplicate is the lower-confidence one, whatever the input order.
  const FramePrediction swapped =
      MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.8), PerfectPrediction(g.objects[0], 0.9)});
  EXPECT_NEAR(*Evaluate({g}, {swapped}, Protocol(Protocol::kStrict)).categories[0].ApIou50(), 1.0, 1e-12);
  // Two GT, two predictions each nearest a different GT: strict = centerpose.
  const FrameAnnotation g2 = MakeFrame("s", 0, {Book(1, -0.15), Book(2, 0.15)});
  const FramePrediction p2 =
      MakeFramePrediction(g2, {PerfectPrediction(g2.objects[0], 0.9), PerfectPrediction(g2.objects[1], 0.8)});
  EXPECT_EQ(*Evaluate({g2}, {p2}, Protocol(Protocol::kStrict)).categories[0].ApIou50(),
            *Evaluate({g2}, {p2}, Protocol(Protocol::kCenterPose)).categories[0].ApIou50());
  EXPECT_EQ(Evaluate({g2}, {p2}, Protocol(Protocol::kCenterPose)).categories[0].predictions.shared_gt, 0);
  // The same GT in two frames is two GTs.
  const FrameAnnotation g1 = MakeFrame("s", 1, {Book(1, 0.0)});
  const FramePrediction p1 = MakeFramePrediction(g1, {PerfectPrediction(g1.objects[0], 0.7)});
  const FramePrediction p0 = MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9)});
  EXPECT_EQ(Evaluate({g, g1}, {p0, p1}, Protocol(Protocol::kCenterPose)).categories[0].predictions.shared_gt,
            0);
}

// Recall counts each GT once: two predictions on one GT of two, under nearest
// matching, detect 1 of 2 (while AP, which counts both, reaches 1 at recall 1).
TEST(Evaluator, RecallCountsEachDetectedGtOnce) {
  const FrameAnnotation g = MakeFrame("s", 0, {Book(1, -0.15), Book(2, 0.15)});
  const FramePrediction both_on_first =
      MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), PerfectPrediction(g.objects[0], 0.8)});
  const CategoryReport cp = Evaluate({g}, {both_on_first}, Protocol(Protocol::kCenterPose)).categories[0];
  EXPECT_EQ(cp.predictions.matched, 2);
  EXPECT_EQ(cp.GtDetected(), 1);
  ASSERT_TRUE(cp.Recall().has_value());
  EXPECT_DOUBLE_EQ(*cp.Recall(), 0.5);
  // One prediction per GT: both detected.
  const FramePrediction one_each =
      MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), PerfectPrediction(g.objects[1], 0.8)});
  EXPECT_DOUBLE_EQ(*Evaluate({g}, {one_each}, Protocol(Protocol::kStrict)).categories[0].Recall(), 1.0);
  // No prediction: recall 0, not undefined; no GT: undefined.
  const FramePrediction none = MakeFramePrediction(g, {});
  EXPECT_DOUBLE_EQ(*Evaluate({g}, {none}, EvalOptions()).categories[0].Recall(), 0.0);
  CategoryReport empty;
  EXPECT_FALSE(empty.Recall().has_value());
}

// The AP-above-1 note names the causes that apply, with their counts.
TEST(ReportWriters, ApAboveOneNoteNamesItsCauses) {
  const FrameAnnotation g = MakeFrame("s", 0, {Book(1, 0.0)});
  // One GT, one perfect prediction: no AP above 1, no note.
  const FramePrediction one = MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9)});
  EXPECT_EQ(ApAboveOneNote(Evaluate({g}, {one}, Protocol(Protocol::kCenterPose))), "");
  // Two perfect predictions of it: AP@0.5 = 2 from the shared GT, nothing unmatched.
  const FramePrediction two =
      MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), PerfectPrediction(g.objects[0], 0.8)});
  const std::string shared = ApAboveOneNote(Evaluate({g}, {two}, Protocol(Protocol::kCenterPose)));
  EXPECT_NE(shared.find("1 matched prediction landed on a GT already matched"), std::string::npos) << shared;
  EXPECT_EQ(shared.find("worst value"), std::string::npos) << shared;
  // A perfect prediction and a failed pose: only at IoU 0 (the worst IoU passes
  // threshold 0) are there 2 hits for 1 GT, under strict matching too.
  PredictedObject failed = Shifted(g.objects[0], 0.1, 0.95);
  failed.pose_status = PoseStatus::kTooFewPoints;
  const FramePrediction with_failed = MakeFramePrediction(g, {PerfectPrediction(g.objects[0], 0.9), failed});
  for (cpsim::Protocol proto : {Protocol::kCenterPose, Protocol::kStrict}) {
    SCOPED_TRACE(ProtocolName(proto));
    const EvalReport r = Evaluate({g}, {with_failed}, EvalOptions::ForProtocol(proto));
    EXPECT_GT((*r.categories[0].metrics[kMetricIou].ap)[0], 1.0);
    EXPECT_LE(*r.categories[0].ApIou50(), 1.0);
    const std::string note = ApAboveOneNote(r);
    EXPECT_NE(note.find("the 1 unmatched, duplicate, failed or invalid prediction counts as hits"),
              std::string::npos)
        << note;
    EXPECT_EQ(note.find("already matched"), std::string::npos) << note;
  }
}

TEST(Evaluator, UnmatchedAndFailedPredictionsAreCountedAsMisses) {
  // GT A kept; GT B barely visible (not kept). Predictions: a perfect one of A
  // (0.9), a failed pose (0.95), a perfect one of B (0.85: nearest GT not kept ->
  // unmatched, confidence 0 under centerpose).
  const ObjectAnnotation a = Book(1, -0.15);
  const ObjectAnnotation b = Book(2, 0.15, 0.05);
  const FrameAnnotation g = MakeFrame("s", 0, {a, b});
  PredictedObject failed = Shifted(a, 0.1, 0.95);
  failed.pose_status = PoseStatus::kTooFewPoints;
  const FramePrediction p =
      MakeFramePrediction(g, {PerfectPrediction(a, 0.9), failed, PerfectPrediction(b, 0.85)});
  for (cpsim::Protocol proto : {Protocol::kCenterPose, Protocol::kStrict}) {
    SCOPED_TRACE(ProtocolName(proto));
    const EvalReport r = Evaluate({g}, {p}, EvalOptions::ForProtocol(proto));
    const CategoryReport& c = r.categories[0];
    // Ranked: failed (miss), A (hit), B (miss): recall [0, 1, 1], precision
    // [0, 1/2, 1/3]: AP = 1 x 1/2.
    EXPECT_NEAR(*c.ApIou50(), 0.5, 1e-12);
    EXPECT_EQ(c.gt_denominator, 1);  // B is not kept
    EXPECT_EQ(c.predictions.evaluated, 3);
    EXPECT_EQ(c.predictions.matched, 1);
    EXPECT_EQ(c.predictions.unmatched, 1);
    EXPECT_EQ(c.predictions.pose_failed, 1);
    EXPECT_EQ(c.predictions.pose_failures.at("too_few_points"), 1);
    EXPECT_NEAR(*c.MeanError2d(), 0.0, 1e-12);                        // matched only
    EXPECT_NEAR(*c.mean_error_2d_all, (0.0 + 0.1 + 0.1) / 3, 1e-12);  // worst values included
  }
  // Frame-level: a frame whose only kept GT is outside the image does not count,
  // and its predictions are reported as skipped.
  const ObjectAnnotation out = MakeGt("book", 1, UprightPose(3.0, 0.0, 1.5), kBookDims);
  const FrameAnnotation g_out = MakeFrame("s", 1, {out});
  const EvalReport r2 =
      Evaluate({g, g_out}, {p, MakeFramePrediction(g_out, {PerfectPrediction(out, 0.9)})}, EvalOptions());
  EXPECT_EQ(r2.categories[0].frames.frames, 2);
  EXPECT_EQ(r2.categories[0].frames.frames_counted, 1);
  EXPECT_EQ(r2.categories[0].frames.predictions_skipped, 1);
  EXPECT_EQ(r2.categories[0].predictions.evaluated, 3);
  // A GT behind the camera does not make a frame count either.
  const ObjectAnnotation behind = MakeGt("book", 1, UprightPose(0.0, 0.0, -1.5), kBookDims);
  const EvalReport r3 = Evaluate({MakeFrame("s", 2, {behind})}, {FramePrediction{"s", 2, {}}}, EvalOptions());
  EXPECT_EQ(r3.categories[0].frames.frames_counted, 0);
  EXPECT_FALSE(r3.categories[0].ApIou50().has_value());
}

TEST(Evaluator, SymmetricCategoryIsSweptNonSymmetricIsNot) {
  // Square cross-section, "cylinder-like" box.
  const Vec3 dims(0.08, 0.25, 0.08);
  const double step_deg = 3.6;
  for (double phi_deg : {36.0, 37.0, 100.8, -61.0}) {
    SCOPED_TRACE(phi_deg);
    for (const char* cat : {"bottle", "book"}) {
      const ObjectAnnotation g = MakeGt(cat, 1, UprightPose(0.02, 0.05, 1.0, 0.4), dims);
      const Rigid3 turned(g.cam_from_object.rotation * AxisAngle(Vec3::UnitY(), phi_deg * kDeg),
                          g.cam_from_object.translation);
      const FrameAnnotation f = MakeFrame("s", 0, {g});
      const EvalReport r =
          Evaluate({f}, {MakeFramePrediction(f, {MakePrediction(cat, 0.9, turned, dims)})}, EvalOptions());
      const CategoryReport& c = r.categories[0];
      const double iou = *c.metrics[kMetricIou].mean;
      const double az = *c.metrics[kMetricAzimuth].mean;
      const double e2d = *c.MeanError2d();
      if (std::string(cat) == "bottle") {
        // Within the rotation step: IoU at least that of a half-step turn, 1 on the grid.
        Box3 gb;
        gb.dims = dims;
        const double half_step_iou = Iou3d(RotateBoxAboutUp(gb, 0.5 * step_deg * kDeg), gb).iou;
        EXPECT_GE(iou, half_step_iou - 1e-12);
        EXPECT_LE(az, 0.5 * step_deg + 1e-9);
        EXPECT_LT(e2d, 0.005);
        if (std::abs(std::remainder(phi_deg, step_deg)) < 1e-9) {
          EXPECT_NEAR(iou, 1.0, 1e-9);
          EXPECT_NEAR(az, 0.0, 1e-9);
          EXPECT_NEAR(e2d, 0.0, 1e-9);
        }
      } else {
        // Not rotated: the full turn shows in IoU, azimuth and 2D error.
        EXPECT_NEAR(az, std::abs(std::remainder(phi_deg, 360.0)), 1e-9);
        EXPECT_LT(iou, 0.9);
        EXPECT_GT(e2d, 0.005);
      }
    }
  }
}

TEST(Evaluator, UnscaledPoseGetsWorst3dMetricsButMeasured2d) {
  const ObjectAnnotation g = Book(1, 0.0);
  const FrameAnnotation f = MakeFrame("s", 0, {g});
  // Unit-height prediction: the same pose scaled about the camera centre by 1 / h
  // (projections unchanged), scale not recovered.
  const double s = 1.0 / g.dims.y();
  PredictedObject p = MakePrediction(
      "book", 0.9, Rigid3(g.cam_from_object.rotation, s * g.cam_from_object.translation), s * g.dims);
  p.scale_ok = false;
  p.scale_method = "none";
  const EvalReport r = Evaluate({f}, {MakeFramePrediction(f, {p})}, EvalOptions());
  const CategoryReport& c = r.categories[0];
  EXPECT_EQ(c.predictions.matched, 1);
  EXPECT_EQ(c.predictions.scale_failed, 1);
  EXPECT_FALSE(c.metrics[kMetricIou].mean.has_value());  // not measured
  EXPECT_FALSE(c.metrics[kMetricAdd].mean.has_value());
  EXPECT_FALSE(c.metrics[kMetricScale].mean.has_value());
  EXPECT_NEAR(*c.ApIou50(), 0.0, 1e-12);  // worst value: a miss
  EXPECT_NEAR(*c.MeanError2d(), 0.0, 1e-9);
  EXPECT_NEAR(*c.metrics[kMetricAzimuth].mean, 0.0, 1e-9);
  EXPECT_NEAR(*c.metrics[kMetricRelDims].mean, 0.0, 1e-9);
  // Comparing the unit-height box as is (require_metric_scale false): IoU is that
  // of the scaled box, measured.
  EvalOptions o;
  o.require_metric_scale = false;
  const CategoryReport c2 = Evaluate({f}, {MakeFramePrediction(f, {p})}, o).categories[0];
  ASSERT_TRUE(c2.metrics[kMetricIou].mean.has_value());
  EXPECT_LT(*c2.metrics[kMetricIou].mean, 0.1);
}

TEST(Evaluator, DegenerateInputsGiveDefinedNumbers) {
  // Empty dataset: no categories; the mean row is undefined, written as n/a/null.
  {
    Evaluator ev;
    const EvalReport r = ev.Finish();
    EXPECT_EQ(r.frames, 0);
    EXPECT_TRUE(r.categories.empty());
    EXPECT_FALSE(r.mean.ApIou50().has_value());
    const std::string json = DumpJson(ReportToJson(r));
    EXPECT_EQ(json.find("NaN"), std::string::npos);
    EXPECT_NE(json.find("null"), std::string::npos);
    EXPECT_NE(ReportToMarkdown(r).find("n/a"), std::string::npos);
  }
  // GT but no predictions: AP 0 (recall 0), means undefined.
  {
    const FrameAnnotation g = MakeFrame("s", 0, {Book(1, 0.0)});
    const EvalReport r = Evaluate({g}, {MakeFramePrediction(g, {})}, EvalOptions());
    EXPECT_EQ(*r.categories[0].ApIou50(), 0.0);
    EXPECT_FALSE(r.categories[0].MeanError2d().has_value());
    EXPECT_FALSE(r.categories[0].mean_error_2d_all.has_value());
  }
  // Predictions but no GT of their category: not evaluated, AP undefined.
  {
    const FrameAnnotation g = MakeFrame("s", 0, {Book(1, 0.0)});
    const ObjectAnnotation cup = MakeGt("cup", 1, UprightPose(0, 0, 1), Vec3(0.1, 0.1, 0.1));
    const EvalReport r =
        Evaluate({g}, {MakeFramePrediction(g, {PerfectPrediction(cup, 0.9)})}, EvalOptions());
    EXPECT_FALSE(Cat(r, "cup").ApIou50().has_value());
    EXPECT_EQ(Cat(r, "cup").frames.predictions_skipped, 1);
    EXPECT_EQ(*Cat(r, "book").ApIou50(), 0.0);
    // The mean row averages defined values only.
    EXPECT_EQ(*r.mean.ApIou50(), 0.0);
  }
  // NaN prediction keypoints with pose "ok": counted invalid, worst values.
  // Zero-volume predicted box: IoU 0, defined.
  {
    const FrameAnnotation g = MakeFrame("s", 0, {Book(1, 0.0)});
    PredictedObject nan_pred = PerfectPrediction(g.objects[0], 0.9);
    nan_pred.kps_3d_cam[3].x() = std::numeric_limits<double>::quiet_NaN();
    PredictedObject flat = PerfectPrediction(g.objects[0], 0.8);
    for (auto& k : flat.kps_3d_cam) k = flat.kps_3d_cam[0];
    const EvalReport r = Evaluate({g}, {MakeFramePrediction(g, {nan_pred, flat})}, EvalOptions());
    const CategoryReport& c = r.categories[0];
    EXPECT_EQ(c.predictions.invalid, 1);
    EXPECT_EQ(c.predictions.matched, 1);
    EXPECT_EQ(*c.metrics[kMetricIou].mean, 0.0);
    const std::string json = DumpJson(ReportToJson(r));
    EXPECT_EQ(json.find("NaN"), std::string::npos);
    for (int m = 0; m < kNumMetrics; ++m) {
      for (double v : *c.metrics[m].ap) EXPECT_TRUE(std::isfinite(v));
    }
  }
}

TEST(Evaluator, BadInputThrowsOneLineInputErrors) {
  const FrameAnnotation g = MakeFrame("s", 3, {Book(1, 0.0)});
  Evaluator ev;
  // Prediction for another frame.
  FramePrediction wrong = MakeFramePrediction(g, {});
  wrong.frame_index = 4;
  try {
    ev.AddFrame(g, wrong);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("s frame 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("frame_index"), std::string::npos) << e.what();
  }
  // Non-finite GT keypoints.
  FrameAnnotation bad = g;
  bad.objects[0].keypoints_3d[2].z() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(ev.AddFrame(bad, MakeFramePrediction(bad, {})), InputError);
  // Non-finite score.
  PredictedObject p = PerfectPrediction(g.objects[0], 0.9);
  p.score = std::numeric_limits<double>::quiet_NaN();
  try {
    ev.AddFrame(g, MakeFramePrediction(g, {p}));
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].score"), std::string::npos) << e.what();
  }
  // Nothing was recorded by the failed calls.
  EXPECT_EQ(ev.records().frames, 0);
  // Options are checked, naming the field.
  EvalOptions o;
  o.visibility_threshold = 2;
  try {
    Evaluator bad_ev(o);
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("visibility_threshold"), std::string::npos);
  }
  o = EvalOptions();
  o.symmetry.rotations = 0;
  EXPECT_THROW(Evaluator{o}, InputError);
  EXPECT_THROW(ParseProtocol("coco"), InputError);
}

std::string EvaluateToRecords(const testing::SyntheticEval& s, size_t begin, size_t end, const EvalOptions& o,
                              EvalReport* report = nullptr) {
  std::ostringstream out;
  Evaluator ev(o);
  ev.SetRecordsOutput(&out);
  for (size_t i = begin; i < end; ++i) ev.AddFrame(s.gt[i], s.pred[i]);
  if (report) *report = ev.Finish();
  return out.str();
}

void WriteText(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(Records, MergedShardsGiveTheSameReportAsOneRun) {
  const testing::SyntheticEval s = testing::MakeSyntheticEval(60, 5);
  const auto dir = testing::TestTempDir();
  for (cpsim::Protocol proto : {Protocol::kCenterPose, Protocol::kObjectron, Protocol::kStrict}) {
    SCOPED_TRACE(ProtocolName(proto));
    const EvalOptions o = EvalOptions::ForProtocol(proto);
    EvalReport whole;
    const std::string all = EvaluateToRecords(s, 0, 60, o, &whole);
    WriteText(dir / "all.jsonl", all);
    WriteText(dir / "a.jsonl", EvaluateToRecords(s, 0, 17, o));
    WriteText(dir / "b.jsonl", EvaluateToRecords(s, 17, 41, o));
    WriteText(dir / "c.jsonl", EvaluateToRecords(s, 41, 60, o));
    const std::string expected = DumpJson(ReportToJson(whole));
    // Sanity: the set exercises every outcome.
    const CategoryReport& m = whole.mean;
    EXPECT_GT(m.predictions.matched, 50);
    EXPECT_GT(m.predictions.pose_failed, 0);
    EXPECT_GT(m.predictions.unmatched, 0);
    EXPECT_GT(m.frames.predictions_skipped + m.predictions.scale_failed, 0);
    // Nearest matching sees GTs matched twice (read back from the records' gt_index).
    if (proto != Protocol::kStrict) {
      EXPECT_GT(m.predictions.shared_gt, 0);
    } else {
      EXPECT_EQ(m.predictions.shared_gt, 0);
      EXPECT_GT(m.predictions.duplicates, 0);
    }
    // Read back in one piece and as merged shards: identical reports.
    EXPECT_EQ(DumpJson(ReportToJson(ComputeReport(ReadRecordsFiles({dir / "all.jsonl"})))), expected);
    EXPECT_EQ(DumpJson(ReportToJson(
                  ComputeReport(ReadRecordsFiles({dir / "a.jsonl", dir / "b.jsonl", dir / "c.jsonl"})))),
              expected);
    if (proto != Protocol::kObjectron) {
      // Ranked protocols do not depend on the shard order.
      EXPECT_EQ(DumpJson(ReportToJson(
                    ComputeReport(ReadRecordsFiles({dir / "c.jsonl", dir / "a.jsonl", dir / "b.jsonl"})))),
                expected);
    }
  }
  // Records of different options do not merge.
  WriteText(dir / "cp.jsonl", EvaluateToRecords(s, 0, 5, EvalOptions()));
  WriteText(dir / "obj.jsonl", EvaluateToRecords(s, 5, 10, EvalOptions::ForProtocol(Protocol::kObjectron)));
  EXPECT_THROW(ReadRecordsFiles({dir / "cp.jsonl", dir / "obj.jsonl"}), InputError);
}

TEST(Records, MalformedFilesNameFileAndLine) {
  const auto dir = testing::TestTempDir();
  const testing::SyntheticEval s = testing::MakeSyntheticEval(3, 9);
  std::string text = EvaluateToRecords(s, 0, 3, EvalOptions());
  // Corrupt the third line's outcome.
  size_t line_start = 0;
  for (int i = 0; i < 2; ++i) line_start = text.find('\n', line_start) + 1;
  const size_t pos = text.find("\"outcome\":\"", line_start);
  ASSERT_NE(pos, std::string::npos);
  const size_t line_no =
      static_cast<size_t>(std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n')) + 1;
  text.replace(pos, std::string("\"outcome\":\"").size(), "\"outcome\":\"x");
  WriteText(dir / "bad.jsonl", text);
  try {
    ReadRecordsFiles({dir / "bad.jsonl"});
    FAIL() << "no exception";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.jsonl:" + std::to_string(line_no)), std::string::npos) << what;
    EXPECT_NE(what.find("outcome"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos);
  }
  WriteText(dir / "empty.jsonl", "");
  EXPECT_THROW(ReadRecordsFiles({dir / "empty.jsonl"}), InputError);
  EXPECT_THROW(ReadRecordsFiles({dir / "missing.jsonl"}), InputError);
}

TEST(Evaluator, IsDeterministic) {
  const testing::SyntheticEval s = testing::MakeSyntheticEval(25, 77);
  const std::string a = EvaluateToRecords(s, 0, 25, EvalOptions());
  const std::string b = EvaluateToRecords(s, 0, 25, EvalOptions());
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.find("NaN"), std::string::npos);
  // One header line, one line per frame, one per evaluated prediction.
  Evaluator ev;
  for (size_t i = 0; i < s.gt.size(); ++i) ev.AddFrame(s.gt[i], s.pred[i]);
  EXPECT_EQ(static_cast<size_t>(std::count(a.begin(), a.end(), '\n')),
            1 + s.gt.size() + ev.records().predictions.size());
}

TEST(ReportWriters, TablesAreConsistent) {
  const testing::SyntheticEval s = testing::MakeSyntheticEval(40, 21);
  EvalReport r;
  EvaluateToRecords(s, 0, 40, EvalOptions(), &r);
  const std::string csv = ReportToCsv(r);
  // Header + one row per category + the mean row, each with the same number of fields.
  std::istringstream in(csv);
  std::string line;
  std::vector<size_t> fields;
  while (std::getline(in, line))
    fields.push_back(static_cast<size_t>(std::count(line.begin(), line.end(), ',')) + 1);
  EXPECT_EQ(fields.size(), r.categories.size() + 2);
  for (size_t f : fields) EXPECT_EQ(f, fields[0]);
  EXPECT_EQ(fields[0],
            22u + (kNumMetrics - 1) + kNumMetrics * kNumThresholds);  // 22 headline columns (docs/report.md)
  {
    std::istringstream header(csv.substr(0, csv.find('\n')));
    std::set<std::string> names;
    std::string name;
    while (std::getline(header, name, ','))
      EXPECT_TRUE(names.insert(name).second) << "duplicate column " << name;
  }
  const std::string md = ReportToMarkdown(r);
  EXPECT_NE(md.find("Protocol: **centerpose**"), std::string::npos);
  for (const auto& c : r.categories) EXPECT_NE(md.find("| " + c.category + " |"), std::string::npos);
  const OrderedJson j = ReportToJson(r);
  EXPECT_EQ(j["protocol"], "centerpose");
  EXPECT_EQ(j["categories"].size(), r.categories.size());
  EXPECT_EQ(j["mean"]["headline"]["ap_iou_50"].get<double>(), *r.mean.ApIou50());
  // Files are written atomically into the folder.
  const auto dir = testing::TestTempDir();
  WriteReportFiles(dir, r);
  EXPECT_TRUE(std::filesystem::exists(dir / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report.json"));
  EXPECT_TRUE(std::filesystem::exists(dir / "report.csv"));
}

}  // namespace
}  // namespace cpsim

namespace cpsim {
namespace {

TEST(EvaluateStored, MatchesTheInMemoryEvaluatorAndRejectsIncompleteFiles) {
  const testing::SyntheticEval s = testing::MakeSyntheticEval(30, 31);
  const auto dir = testing::TestTempDir();
  testing::WriteSyntheticEval(s, dir / "data", dir / "pred");
  EvalReport in_memory;
  EvaluateToRecords(s, 0, s.gt.size(), EvalOptions(), &in_memory);
  std::ostringstream records;
  const EvalReport stored = EvaluateStoredPredictions(dir / "data", dir / "pred", EvalOptions(), &records);
  EXPECT_EQ(DumpJson(ReportToJson(stored)), DumpJson(ReportToJson(in_memory)));
  EXPECT_EQ(records.str(), EvaluateToRecords(s, 0, s.gt.size(), EvalOptions()));

  // A frame without its prediction line.
  testing::SyntheticEval short_set = s;
  short_set.pred.erase(short_set.pred.begin() + 7);
  WritePredictions(dir / "pred_short", PredictionMeta(), short_set.pred);
  try {
    EvaluateStoredPredictions(dir / "data", dir / "pred_short", EvalOptions());
    FAIL() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("1 missing, first: dataset 'synthetic', frame 7"), std::string::npos)
        << e.what();
  }
  // A frame given twice, and an unknown dataset.
  testing::SyntheticEval twice = s;
  twice.pred[8] = twice.pred[7];
  WritePredictions(dir / "pred_twice", PredictionMeta(), twice.pred);
  EXPECT_THROW(EvaluateStoredPredictions(dir / "data", dir / "pred_twice", EvalOptions()), InputError);
  testing::SyntheticEval other = s;
  other.pred[0].dataset = "other";
  WritePredictions(dir / "pred_other", PredictionMeta(), other.pred);
  EXPECT_THROW(EvaluateStoredPredictions(dir / "data", dir / "pred_other", EvalOptions()), InputError);
}

}  // namespace
}  // namespace cpsim
