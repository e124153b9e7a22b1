#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/prediction.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

PredictedObject MakeObject(bool ok) {
  PredictedObject p;
  p.category = "cup";
  p.score = 0.8;
  p.ct = Vec2(100.5, 200.25);
  p.bbox = Box2{50, 60, 150, 260};
  for (int j = 0; j < 8; ++j) {
    p.kps_displacement_mean[j] = Vec2(10 + j, 20 + j);
    p.kps_heatmap_mean[j] = j == 3 ? Vec2(kInvalidKeypoint, kInvalidKeypoint) : Vec2(11 + j, 21 + j);
  }
  p.obj_scale = Vec3(0.8, 1, 0.8);
  p.pose_status = ok ? PoseStatus::kOk : PoseStatus::kTooFewPoints;
  p.cam_from_object = Rigid3(AxisAngle(Vec3(0, 1, 0), 0.3), Vec3(0, 0, 1.5));
  p.kps_3d_cam = TransformKeypoints(p.cam_from_object, CuboidKeypoints(Vec3(0.8, 1, 0.8)));
  p.scale_ok = ok;
  return p;
}

TEST(Prediction, RoundTripKeepsSentinelAndStatus) {
  const auto dir = testing::TestTempDir();
  FramePrediction f;
  f.dataset = "cup";
  f.frame_index = 7;
  f.objects = {MakeObject(true), MakeObject(false)};
  PredictionMeta meta;
  meta.info["strategy"] = "disp_heatmap";
  WritePredictions(dir, meta, {f, f});
  const auto back = ReadPredictions(dir);
  ASSERT_EQ(back.size(), 2u);
  ASSERT_EQ(back[0].objects.size(), 2u);
  const auto& a = back[0].objects[0];
  EXPECT_EQ(a.kps_heatmap_mean[3], Vec2(kInvalidKeypoint, kInvalidKeypoint));
  EXPECT_TRUE(testing::PosesNear(a.cam_from_object, f.objects[0].cam_from_object, 1e-15, 0));
  EXPECT_EQ(back[0].objects[1].pose_status, PoseStatus::kTooFewPoints);
  // A failed pose is written as zeros, never NaN.
  EXPECT_EQ(back[0].objects[1].kps_3d_cam[0], Vec3::Zero());
  EXPECT_EQ(ReadPredictionMeta(dir).info["strategy"], "disp_heatmap");
}

TEST(Prediction, BadLineIsNamed) {
  const auto dir = testing::TestTempDir();
  WritePredictions(dir, PredictionMeta{}, {});
  std::ofstream(dir / "predictions.jsonl")
      << "{\"dataset\":\"cup\",\"frame_index\":0,\"objects\":[]}\n{bad\n";
  try {
    ReadPredictions(dir);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("predictions.jsonl:2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cpsim
