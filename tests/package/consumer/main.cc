// Uses the installed cpsim::pipeline as an outside project would: decodes a
// head set, solves PnP and computes 3D IoUs, each checked against an
// independent answer.
//   cpsim_consumer DECODE_FIXTURE_DIR IOU_PAIRS_JSON
// DECODE_FIXTURE_DIR: heads (.npy) and CenterPose's own decoder output on them
// (expected_rep3.json: rep_mode 3 = Displacement); IOU_PAIRS_JSON: box pairs
// with Objectron's iou.py result (tests/data/README.md says how both were made).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/version.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/eval/iou3d.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/pose/pose_solver.h"

namespace {

int g_failures = 0;

void Check(bool ok, const std::string& what) {
  std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) ++g_failures;
}

// The Displacement keypoints of CenterPose's decoder equal cpsim's to 1e-4 grid units.
void DecodeFixture(const std::string& dir) {
  using namespace cpsim;
  const Heads heads = ReadHeadsNpy(dir, LetterboxTransform::CenterPose(512, 512));
  const Json ref = ReadJsonFile(dir + "/expected_rep3.json");
  DecodeOptions options;
  options.strategy = Strategy::kDisplacement;
  Decoder decoder(options);
  const std::vector<Detection> dets = decoder.DecodeCandidates(heads, 0.05);
  const Json& expected = ref.at("detections");
  Check(
      dets.size() == expected.size() && !dets.empty(),
      "decode: " + std::to_string(dets.size()) + " detections, reference " + std::to_string(expected.size()));
  double worst = 0.0;
  for (size_t i = 0; i < dets.size() && i < expected.size(); ++i) {
    worst = std::max(worst, std::abs(dets[i].score - expected[i].at("score").get<double>()));
    const Json& kps = expected[i].at("kps_displacement_mean");
    for (size_t j = 0; j < kNumVertices; ++j) {
      worst = std::max(worst, std::abs(dets[i].grid.kps_displacement_mean[j].x() - kps[2 * j].get<double>()));
      worst =
          std::max(worst, std::abs(dets[i].grid.kps_displacement_mean[j].y() - kps[2 * j + 1].get<double>()));
    }
  }
  Check(worst < 1e-4, "decode: max |cpsim - CenterPose| = " + std::to_string(worst) + " (< 1e-4)");
}

// PnP on the exact projections of a known unit-height box recovers its pose.
void SolveKnownPose() {
  using namespace cpsim;
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Box3 box;
  box.dims = Vec3(0.8, 1.0, 0.6);  // relative dims (x/y, 1, z/y): the unit-height model
  const Rigid3 cam_from_object(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vec3(0.3, 1.0, 0.2).normalized())),
                               Vec3(0.1, -0.05, 3.0));
  const Keypoints3 model = box.Keypoints();
  PoseInput input;
  for (int j = 0; j < kNumVertices; ++j) {
    input.points_px.push_back(k.Project(cam_from_object * model[static_cast<size_t>(j) + 1]));
    input.vertex_indices.push_back(j);
  }
  input.predicted_relative_dims = box.dims;
  const PoseResult pose = EstimatePose(input, k, PoseSolverOptions{});
  Check(pose.ok(), "pnp: " + pose.ToString());
  const double dt = (pose.cam_from_object.translation - cam_from_object.translation).norm();
  const double dr = pose.cam_from_object.rotation.angularDistance(cam_from_object.rotation);
  Check(dt < 1e-6 && dr < 1e-6,
        "pnp: translation error " + std::to_string(dt) + ", rotation error " + std::to_string(dr) + " rad");
}

// Objectron's iou.py on 67 box pairs.
void IouPairs(const std::string& file) {
  using namespace cpsim;
  const Json j = ReadJsonFile(file);
  const Json& pairs = j.at("pairs");
  const JsonPath at(file);
  double worst = 0.0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Iou3dResult r = Iou3dKeypoints(GetKeypoints3(pairs[i].at("a"), at[i] / "a"),
                                         GetKeypoints3(pairs[i].at("b"), at[i] / "b"));
    worst = std::max(worst, std::abs(r.iou - pairs[i].at("iou").get<double>()));
  }
  Check(pairs.size() == 67 && worst < 1e-9, "iou3d: " + std::to_string(pairs.size()) +
                                                " pairs, max |cpsim - Objectron| = " + std::to_string(worst));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: cpsim_consumer DECODE_FIXTURE_DIR IOU_PAIRS_JSON\n");
    return 2;
  }
  std::printf("cpsim %s\n", cpsim::kCpsimVersion);
  try {
    DecodeFixture(argv[1]);
    SolveKnownPose();
    IouPairs(argv[2]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cpsim_consumer: %s\n", e.what());
    return 1;
  }
  std::printf("%d failures\n", g_failures);
  return g_failures == 0 ? 0 : 1;
}
