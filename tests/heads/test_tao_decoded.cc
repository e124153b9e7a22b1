// Models in TAO's decoded layout (pipeline/heads/tao_decoded.h,
// pipeline/decode/tao_rows.h): tests/data/onnx/tao_decoded.onnx outputs constant
// rows that are the exact projection of the known boxes of
// tao_decoded_truth.json (make_tao_decoded_model.py); cpsim must read them, map
// them back through the letterbox (the heatmap keypoints too) and recover the
// keypoints and poses.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "pipeline/core/error.h"
#include "pipeline/core/json_io.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/onnx_model.h"
#include "pipeline/infer/frame_infer.h"

namespace cpsim {
namespace {

namespace fs = std::filesystem;
const fs::path kModels = fs::path(CPSIM_SOURCE_DIR) / "tests" / "data" / "onnx";

std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

struct Truth {
  Json j;
  Vec2 Keypoint(int box, int vertex) const {
    const Json& k = j["boxes"][static_cast<size_t>(box)]["keypoints_2d"][static_cast<size_t>(vertex)];
    return Vec2(k[0].get<double>(), k[1].get<double>());
  }
};

Truth ReadTruth() { return Truth{ReadJsonFile(kModels / "tao_decoded_truth.json")}; }

Heads RunModel() {
  OnnxModelOptions o;
  o.model = kModels / "tao_decoded.onnx";
  const OnnxHeadModel model(o);
  EXPECT_TRUE(model.decoded_layout());
  const cv::Mat image(480, 640, CV_8UC3, cv::Scalar(40, 80, 120));
  return model.Run(image);
}

DecodeResult DecodeWith(const Heads& h, Strategy s) {
  DecodeOptions o;
  o.strategy = s;
  return Decode(h, o);
}

TEST(TaoDecoded, RowsAreReadWithTheirTransform) {
  const Heads h = RunModel();
  ASSERT_NE(h.decoded, nullptr);
  EXPECT_TRUE(h.hm.empty());
  EXPECT_EQ(h.transform, LetterboxTransform::CenterPose(640, 480));
  ASSERT_EQ(h.decoded->rows.size(), 100u);
  EXPECT_NEAR(h.decoded->rows[0].score, 0.9, 1e-7);
  EXPECT_NEAR(h.decoded->rows[1].score, 0.6, 1e-7);
  EXPECT_EQ(h.decoded->rows[5].score, 0.0);
  EXPECT_EQ(h.decoded->num_classes(), 1);
  EXPECT_EQ(h.decoded->rows[0].kps_heatmap_mean[6], Vec2(-10000.0, -10000.0));
  h.Check("decoded");  // empty maps are fine with rows
}

TEST(TaoDecoded, DisplacementAndHeatmapKeypointsMapBackToImagePixels) {
  const Truth truth = ReadTruth();
  const Heads h = RunModel();
  // 640 image pixels per 128 grid cells: the heatmap offset (0.5, -0.25) cells is (2.5, -1.25) px.
  const Vec2 offset_px(2.5, -1.25);
  const DecodeResult disp = DecodeWith(h, Strategy::kDisplacement);
  ASSERT_EQ(disp.detections.size(), 2u);  // row 2's score 0.2 is below the keep threshold 0.3
  EXPECT_EQ(disp.num_candidates, 2);
  for (int b = 0; b < 2; ++b) {
    SCOPED_TRACE(b);
    const Detection& d = disp.detections[static_cast<size_t>(b)];
    EXPECT_EQ(d.rank, b);
    EXPECT_NEAR(d.score, b == 0 ? 0.9 : 0.6, 1e-6);  // boxes apart: soft-NMS does not decay them
    ASSERT_EQ(d.points.size(), 8u);
    for (int j = 0; j < 8; ++j) {
      const Vec2 want = truth.Keypoint(b, j);
      EXPECT_LT((d.kps_displacement_mean[static_cast<size_t>(j)] - want).norm(), 1e-3) << j;
      EXPECT_LT((d.points[static_cast<size_t>(j)] - want).norm(), 1e-3) << j;
      if (j < 5) {
        EXPECT_LT((d.kps_heatmap_mean[static_cast<size_t>(j)] - (want + offset_px)).norm(), 1e-3) << j;
      } else {
        EXPECT_TRUE(IsInvalidKeypoint(d.kps_heatmap_mean[static_cast<size_t>(j)])) << j;
      }
    }
    // The box: the projected centre -+ half the extent of the projected corners.
    const Json& c = truth.j["boxes"][static_cast<size_t>(b)]["centre_2d"];
    EXPECT_NEAR(d.ct.x(), c[0].get<double>(), 1e-3);
    EXPECT_NEAR(d.ct.y(), c[1].get<double>(), 1e-3);
    double x_min = 1e9, x_max = -1e9;
    for (int j = 0; j < 8; ++j) {
      x_min = std::min(x_min, truth.Keypoint(b, j).x());
      x_max = std::max(x_max, truth.Keypoint(b, j).x());
    }
    EXPECT_NEAR(d.bbox.x_max - d.bbox.x_min, x_max - x_min, 1e-3);
  }
  // Disp.+Heatmap: d0 h0 ... d4 h4 d5 d6 d7; kps = the model's kps (heatmap where there is one).
  const Detection dh = DecodeWith(h, Strategy::kDispHeatmap).detections.at(0);
  ASSERT_EQ(dh.points.size(), 13u);
  EXPECT_LT((dh.points[1] - (truth.Keypoint(0, 0) + offset_px)).norm(), 1e-3);
  EXPECT_EQ(dh.point_vertex[1], 0);
  EXPECT_LT((dh.points[12] - truth.Keypoint(0, 7)).norm(), 1e-3);
  EXPECT_LT((dh.kps[2] - (truth.Keypoint(0, 2) + offset_px)).norm(), 1e-3);
  EXPECT_LT((dh.kps[7] - truth.Keypoint(0, 7)).norm(), 1e-3);
  // Heatmap: the 5 valid heatmap keypoints only; Distance: the model's kps.
  const Detection hm = DecodeWith(h, Strategy::kHeatmap).detections.at(0);
  ASSERT_EQ(hm.points.size(), 5u);
  EXPECT_EQ(hm.point_vertex.back(), 4);
  const Detection di = DecodeWith(h, Strategy::kDistance).detections.at(0);
  ASSERT_EQ(di.points.size(), 8u);
  EXPECT_LT((di.points[3] - (truth.Keypoint(0, 3) + offset_px)).norm(), 1e-3);
  EXPECT_LT((di.points[6] - truth.Keypoint(0, 6)).norm(), 1e-3);
  // The torch mask bug makes every heatmap keypoint invalid: Disp.+Heatmap becomes Displacement.
  DecodeOptions bug;
  bug.emulate_torch_bool_mask_bug = true;
  EXPECT_EQ(Decode(h, bug).detections.at(0).points.size(), 8u);
  // Sampling needs the dense heatmaps.
  const std::string e = ErrorOf([&] { DecodeWith(h, Strategy::kSampling); });
  EXPECT_NE(e.find("sampling"), std::string::npos) << e;
  EXPECT_NE(e.find("decoded layout"), std::string::npos) << e;
}

TEST(TaoDecoded, InferFrameRecoversTheKnownPoses) {
  const Truth truth = ReadTruth();
  const Heads h = RunModel();
  FrameAnnotation frame;
  frame.category = "cereal_box";
  frame.intrinsics.fx = truth.j["intrinsics"]["fx"].get<double>();
  frame.intrinsics.fy = truth.j["intrinsics"]["fy"].get<double>();
  frame.intrinsics.cx = truth.j["intrinsics"]["cx"].get<double>();
  frame.intrinsics.cy = truth.j["intrinsics"]["cy"].get<double>();
  frame.intrinsics.width = 640;
  frame.intrinsics.height = 480;
  FrameInferOptions o;
  o.decode.strategy = Strategy::kDisplacement;
  o.scale = ScaleMethod::kHeight;
  o.known_height_m = truth.j["boxes"][0]["dims"][1].get<double>();  // box 0's height, 0.3 m
  const FramePrediction p = InferFrame(h, frame, o);
  ASSERT_EQ(p.objects.size(), 2u);
  for (int b = 0; b < 2; ++b) {
    SCOPED_TRACE(b);
    const PredictedObject& obj = p.objects[static_cast<size_t>(b)];
    const Json& tb = truth.j["boxes"][static_cast<size_t>(b)];
    ASSERT_TRUE(obj.PoseOk());
    Mat3 r_true;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        r_true(r, c) = tb["rotation"][static_cast<size_t>(r)][static_cast<size_t>(c)].get<double>();
    const Vec3 t_true(tb["translation"][0].get<double>(), tb["translation"][1].get<double>(),
                      tb["translation"][2].get<double>());
    const Mat3 r = obj.cam_from_object.rotation.toRotationMatrix();
    EXPECT_LT((r - r_true).norm(), 1e-4);
    const Vec3 t = obj.cam_from_object.translation;
    EXPECT_LT((t.normalized() - t_true.normalized()).norm(), 1e-4);
    // Relative dims from obj_scale (w/h, 1, d/h).
    const Vec3 dims(tb["dims"][0].get<double>(), tb["dims"][1].get<double>(), tb["dims"][2].get<double>());
    EXPECT_LT((obj.obj_scale - dims / dims.y()).norm(), 1e-5);
    if (b == 0) {  // the known height is box 0's: its metric pose is exact
      EXPECT_TRUE(obj.scale_ok);
      EXPECT_LT((t - t_true).norm(), 1e-4);
      EXPECT_LT((obj.dims - dims).norm(), 1e-4);
    }
    EXPECT_LT(obj.reprojection_error_px, 1e-2);
  }
}

TEST(TaoDecoded, MissingOrMisshapenOutputsAreOneClearError) {
  OnnxModelOptions o;
  o.model = kModels / "tao_missing_output.onnx";
  const std::string missing = ErrorOf([&] { OnnxHeadModel m(o); });
  EXPECT_NE(missing.find("tao_missing_output.onnx:outputs"), std::string::npos) << missing;
  EXPECT_NE(missing.find("missing kps_heatmap_mean"), std::string::npos) << missing;
  o.model = kModels / "tao_misshapen.onnx";
  const OnnxHeadModel misshapen(o);
  const cv::Mat image(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  const std::string shape = ErrorOf([&] { misshapen.Run(image); });
  EXPECT_NE(shape.find("tao_misshapen.onnx:output 'obj_scale'"), std::string::npos) << shape;
  EXPECT_NE(shape.find("[1, K, 3]"), std::string::npos) << shape;
  EXPECT_NE(shape.find("got 1x100x2"), std::string::npos) << shape;
}

}  // namespace
}  // namespace cpsim
