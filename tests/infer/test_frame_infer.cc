// pipeline/infer: InferFrame / PredictObject on oracle heads of hand-made
// frames (known poses), the scale methods, the summary, the lazy depth, the
// options' validation. Links cpsim_infer only.
#include "pipeline/infer/frame_infer.h"

#include <gtest/gtest.h>

#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/heads/oracle.h"
#include "tests/heads/annotation_builder.h"

namespace cpsim {
namespace {

using testing::OneBoxFrame;

// OneBoxFrame with the ground plane through the box's bottom face.
FrameAnnotation FrameOnPlane() {
  FrameAnnotation f = OneBoxFrame(640, 480);
  const ObjectAnnotation& o = f.objects[0];
  const Vec3 up = o.cam_from_object.rotation * Vec3::UnitY();
  f.ground_plane.normal = up;
  f.ground_plane.point = o.cam_from_object.translation - 0.5 * o.dims.y() * up;
  return f;
}

Heads OracleHeads(const FrameAnnotation& f) {
  return EncodeOracle(f, LetterboxTransform::Make(f.intrinsics.width, f.intrinsics.height, 512, 512));
}

void ExpectTruePose(const PredictedObject& p, const ObjectAnnotation& gt, double tol_m) {
  ASSERT_EQ(p.pose_status, PoseStatus::kOk);
  EXPECT_TRUE(p.scale_ok) << p.scale_status;
  EXPECT_NEAR((p.cam_from_object.translation - gt.cam_from_object.translation).norm(), 0.0, tol_m);
  EXPECT_NEAR((p.dims - gt.dims).norm(), 0.0, tol_m);
  EXPECT_NEAR(p.cam_from_object.rotation.angularDistance(gt.cam_from_object.rotation), 0.0, 1e-4);
}

TEST(InferFrame, OracleHeadsGiveTheTrueMetricPoseForEveryScaleMethod) {
  const FrameAnnotation f = FrameOnPlane();
  const Heads heads = OracleHeads(f);
  const ObjectAnnotation& gt = f.objects[0];
  for (ScaleMethod m : {ScaleMethod::kPlane, ScaleMethod::kHeight, ScaleMethod::kGroundTruth}) {
    FrameInferOptions o;
    o.scale = m;
    o.known_height_m = gt.dims.y();
    FrameInput input;
    input.dataset = "handmade";
    input.frame_index = 4;
    const FramePrediction pred = InferFrame(heads, f, o, input);
    EXPECT_EQ(pred.dataset, "handmade");
    EXPECT_EQ(pred.frame_index, 4);
    ASSERT_EQ(pred.objects.size(), 1u) << ScaleMethodName(m);
    const PredictedObject& p = pred.objects[0];
    EXPECT_EQ(p.category, "cereal_box");
    EXPECT_EQ(p.scale_method, ScaleMethodName(m));
    ExpectTruePose(p, gt, 1e-4);
  }
  // No scale: the unit-height box along the same ray (dims = relative dims).
  FrameInferOptions o;
  o.scale = ScaleMethod::kNone;
  const PredictedObject p = InferFrame(heads, f, o).objects.at(0);
  EXPECT_FALSE(p.scale_ok);
  EXPECT_EQ(p.scale_status, "not_run");
  EXPECT_NEAR(p.dims.y(), 1.0, 1e-12);
  EXPECT_NEAR(p.cam_from_object.translation.z() * gt.dims.y(), gt.cam_from_object.translation.z(), 1e-4);
}

TEST(InferFrame, EqualsDecodeThenPredictObject) {
  const FrameAnnotation f = FrameOnPlane();
  const Heads heads = OracleHeads(f);
  FrameInferOptions o;
  o.decode.strategy = Strategy::kSampling;
  FrameInput input;
  input.frame_index = 9;  // seeds the Sampling draws
  const FramePrediction pred = InferFrame(heads, f, o, input);
  const DecodeResult d = Decode(heads, o.decode, 9);
  ASSERT_EQ(pred.objects.size(), d.detections.size());
  ASSERT_FALSE(d.detections.empty());
  const PredictedObject p = PredictObject(d.detections[0], f, o);
  EXPECT_EQ(ToJson(p), ToJson(pred.objects[0]));
  // Another frame index draws other samples: a (slightly) different pose.
  input.frame_index = 10;
  EXPECT_NE(ToJson(InferFrame(heads, f, o, input).objects[0]), ToJson(p));
}

TEST(InferFrame, SummaryCountsFramesDetectionsAndStatuses) {
  const FrameAnnotation f = FrameOnPlane();
  const Heads heads = OracleHeads(f);
  FrameInferOptions o;
  InferSummary s;
  InferFrame(heads, f, o, {}, &s);
  InferFrame(heads, f, o, {}, &s);
  EXPECT_EQ(s.frames, 2);
  EXPECT_EQ(s.detections, 2);
  EXPECT_EQ(s.pose_status, (std::map<std::string, long long>{{"ok", 2}}));
  EXPECT_EQ(s.scale_status, (std::map<std::string, long long>{{"ok", 2}}));
  // A pose without a target for the oracle scale fails as a counted status.
  FrameAnnotation no_target = f;
  no_target.objects.clear();
  o.scale = ScaleMethod::kGroundTruth;
  InferSummary t;
  const PredictedObject p = InferFrame(heads, no_target, o, {}, &t).objects.at(0);
  EXPECT_FALSE(p.scale_ok);
  EXPECT_EQ(p.scale_status, "no ground-truth target");
  EXPECT_EQ(t.scale_status, (std::map<std::string, long long>{{": failed", 1}}));
  s.Add(t);
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.scale_status.at("ok"), 2);
  EXPECT_EQ(s.scale_status.at(": failed"), 1);
  // dims = gt without a target: the pose is not run.
  o.scale = ScaleMethod::kPlane;
  o.pose.dims_source = DimsSource::kGroundTruth;
  const PredictedObject q = InferFrame(heads, no_target, o).objects.at(0);
  EXPECT_EQ(q.pose_status, PoseStatus::kNotRun);
}

TEST(InferFrame, DepthIsLoadedOnceAndOnlyForAFrameWithDetections) {
  const FrameAnnotation f = FrameOnPlane();
  const ObjectAnnotation& gt = f.objects[0];
  // A depth image that is the box's front surface at the true scale: every ray
  // through a box pixel gets its true depth, so the depth factor is exact.
  const int w = f.intrinsics.width, h = f.intrinsics.height;
  std::vector<float> depth(static_cast<size_t>(w) * h, 0.0f);
  const Rigid3 object_from_cam = gt.cam_from_object.Inverse();
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const Vec3 dir = f.intrinsics.Unproject(Vec2(c, r));
      const Vec3 o = object_from_cam.translation, d = object_from_cam.rotation * dir;
      double t0 = 0.0, t1 = 1e9;
      for (int k = 0; k < 3; ++k) {
        const double half = 0.5 * gt.dims[k];
        double a = (-half - o[k]) / d[k], b = (half - o[k]) / d[k];
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a);
        t1 = std::min(t1, b);
      }
      if (t0 <= t1) depth[static_cast<size_t>(r) * w + c] = static_cast<float>(t0);  // z of dir is 1
    }
  }
  FrameInferOptions o;
  o.scale = ScaleMethod::kDepth;
  int loads = 0;
  FrameInput input;
  input.load_depth = [&]() {
    ++loads;
    return DepthImageView{w, h, depth.data()};
  };
  const PredictedObject p = InferFrame(OracleHeads(f), f, o, input).objects.at(0);
  EXPECT_EQ(loads, 1);
  ExpectTruePose(p, gt, 2e-3);  // float32 depth, median of per-pixel ratios
  // No detection: no depth read.
  const Heads empty = Heads::Zeros(LetterboxTransform::Make(w, h, 512, 512));
  EXPECT_TRUE(InferFrame(empty, f, o, input).objects.empty());
  EXPECT_EQ(loads, 1);
  // The loader's error reaches the caller; without any depth the recovery fails as a status.
  input.load_depth = []() -> DepthImageView {
    throw InputError("frame.json", "key 'image.depth'", "a depth image");
  };
  EXPECT_THROW(InferFrame(OracleHeads(f), f, o, input), InputError);
  const PredictedObject q = InferFrame(OracleHeads(f), f, o).objects.at(0);
  EXPECT_FALSE(q.scale_ok);
  EXPECT_EQ(q.scale_status, "no depth image");
}

TEST(FrameInferOptions, CheckNamesTheField) {
  FrameInferOptions o;
  EXPECT_NO_THROW(o.Check());
  o.scale = ScaleMethod::kHeight;
  try {
    o.Check();
    FAIL() << "a missing height must be refused";
  } catch (const InputError& e) {
    EXPECT_EQ(e.location(), "key 'known_height_m'");
  }
  o.known_height_m = 0.2;
  EXPECT_NO_THROW(o.Check());
  o.decode.keep_threshold = 2.0;
  EXPECT_THROW(o.Check(), InputError);
  o.decode.keep_threshold = 0.3;
  o.depth.quantile = -1.0;
  EXPECT_THROW(o.Check(), InputError);
  // InferFrame checks too.
  o.depth.quantile = 0.5;
  o.known_height_m = -1.0;
  const FrameAnnotation f = FrameOnPlane();
  EXPECT_THROW(InferFrame(OracleHeads(f), f, o), InputError);
}

TEST(FrameInferOptions, ToJsonNamesTheSettings) {
  FrameInferOptions o;
  o.scale = ScaleMethod::kHeight;
  o.known_height_m = 0.25;
  const OrderedJson j = o.ToJson();
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys,
            (std::vector<std::string>{"strategy", "decode", "dims", "post_checks", "scale", "height_m"}));
  EXPECT_EQ(j["strategy"], "disp_heatmap");
  EXPECT_EQ(j["scale"], "height");
  EXPECT_EQ(j["height_m"], 0.25);
  o.scale = ScaleMethod::kGroundTruth;
  o.gt_scale = GtScaleMode::kCentreDepth;
  EXPECT_EQ(o.ToJson()["gt_scale"], "gt_centre_depth");
  EXPECT_FALSE(o.ToJson().contains("height_m"));
}

TEST(ScaleMethod, NamesRoundTripAndUnknownNamesAreRefused) {
  for (ScaleMethod m : {ScaleMethod::kPlane, ScaleMethod::kHeight, ScaleMethod::kDepth,
                        ScaleMethod::kGroundTruth, ScaleMethod::kNone}) {
    EXPECT_EQ(ParseScaleMethod(ScaleMethodName(m)), m);
  }
  EXPECT_EQ(ScaleMethodName(ScaleMethod::kGroundTruth), "gt");
  try {
    ParseScaleMethod("metric");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "--scale");
    EXPECT_NE(std::string(e.what()).find("'metric'"), std::string::npos);
  }
}

}  // namespace
}  // namespace cpsim
