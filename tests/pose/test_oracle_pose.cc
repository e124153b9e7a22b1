// Oracle heads -> decoder -> PoseSolver, end to end without the renderer
// (issue 4, "Must show": every strategy recovers the ground-truth pose from
// oracle heads, Sampling within its sampling noise, on square and non-square
// images with letterbox and stretch pre-processing; docs/reference.md, Letterbox to PnP).
//
// Ground truth: hand-made boxes (tests/heads/annotation_builder.h) with exact
// projections; the oracle encodes the training targets (docs/reference.md#training-targets) with the true
// sub-pixel offsets, so the decoded keypoints equal the projections up to float32 (tests/decode
// OracleRoundTrip checks 1e-4 grid px). PnP on the unit-height cuboid then gives the ground-truth rotation,
// and the ground-truth translation divided by the box's metric height (docs/reference.md#pnp: the model is
// the unit-height cuboid with dims scale / scale[1]).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "pipeline/decode/decoder.h"
#include "pipeline/heads/oracle.h"
#include "pipeline/pose/pose_solver.h"
#include "tests/heads/annotation_builder.h"

namespace cpsim {
namespace {

using testing::MakeFrame;
using testing::MakeIntrinsics;
using testing::MakeObject;

struct ImageCase {
  int image_w, image_h, input_w, input_h;
  ResizeMode mode;
};

std::string CaseName(const ImageCase& c) {
  return std::to_string(c.image_w) + "x" + std::to_string(c.image_h) + "_to_" + std::to_string(c.input_w) +
         "x" + std::to_string(c.input_h) + (c.mode == ResizeMode::kLetterbox ? "_letterbox" : "_stretch");
}

// The image / pre-processing cases of tests/decode OracleRoundTrip.
const std::vector<ImageCase> kCases = {
    {512, 512, 512, 512, ResizeMode::kLetterbox},  {640, 480, 512, 512, ResizeMode::kLetterbox},
    {600, 800, 512, 512, ResizeMode::kLetterbox},  {640, 480, 512, 512, ResizeMode::kStretch},
    {1280, 720, 640, 384, ResizeMode::kLetterbox}, {800, 600, 384, 512, ResizeMode::kStretch},
};

// Two boxes per image (separate frames): the decode tests' box, and a flatter
// one seen from another side and off-centre.
std::vector<FrameAnnotation> FramesFor(const ImageCase& c) {
  const Intrinsics K = MakeIntrinsics(c.image_w, c.image_h, 0.9 * std::max(c.image_w, c.image_h));
  return {MakeFrame(K, {MakeObject(K, Vec3(0.03, 0.02, 1.6), Vec3(0.30, 0.40, 0.22), 35.0, 25.0, 1)}, 0),
          MakeFrame(K, {MakeObject(K, Vec3(-0.10, 0.05, 2.0), Vec3(0.45, 0.25, 0.35), -120.0, 15.0, 1)}, 1)};
}

struct PoseError {
  bool ok = false;
  std::string message;
  double rotation_rad = 0.0;
  double translation_rel = 0.0;            // |t * height - t_gt| / |t_gt|
  double dims_rel = 0.0;                   // max over axes of |dims * height - dims_gt| / dims_gt
  Vec3 rotation_deviation = Vec3::Zero();  // log(R_gt^T R) as an axis-angle vector, camera-independent
};

// Decodes `heads` with `decode`, solves the pose of the single detection with
// predicted dims, and compares it with the frame's only object.
PoseError SolveAndCompare(const FrameAnnotation& f, const Heads& heads, const DecodeOptions& decode,
                          std::uint64_t frame_key) {
  PoseError e;
  const DecodeResult r = Decode(heads, decode, frame_key);
  if (r.detections.size() != 1) {
    e.message = std::to_string(r.detections.size()) + " detections";
    return e;
  }
  const Detection& d = r.detections[0];
  PoseInput in;
  for (size_t i = 0; i < d.points.size(); ++i) {
    if (d.points[i].x() == kInvalidKeypoint) continue;
    in.points_px.push_back(d.points[i]);
    in.vertex_indices.push_back(d.point_vertex[i]);
  }
  in.predicted_relative_dims = d.obj_scale;
  in.category = f.objects[0].category;
  const PoseResult p = EstimatePose(in, f.intrinsics, PoseSolverOptions());
  e.ok = p.ok();
  e.message = p.ToString();
  if (!e.ok) return e;
  const ObjectAnnotation& gt = f.objects[0];
  const double height = gt.dims.y();
  e.rotation_rad = RotationAngle(p.cam_from_object.rotation, gt.cam_from_object.rotation);
  e.translation_rel = (p.cam_from_object.translation * height - gt.cam_from_object.translation).norm() /
                      gt.cam_from_object.translation.norm();
  e.dims_rel = ((p.dims * height - gt.dims).cwiseAbs().array() / gt.dims.array()).maxCoeff();
  const Eigen::AngleAxisd aa(gt.cam_from_object.rotation.conjugate() * p.cam_from_object.rotation);
  e.rotation_deviation = aa.angle() * aa.axis();
  return e;
}

// Precondition of exact heatmap points (as in OracleRoundTrip): all 8 corners
// in the image and in 8 different grid cells (hp_offset is one map shared by
// the 8 vertex channels).
void ExpectCornersInDistinctCells(const FrameAnnotation& f, const LetterboxTransform& tr) {
  std::set<std::pair<int, int>> cells;
  for (int j = 1; j <= 8; ++j) {
    const Vec2 px = f.objects[0].keypoints_2d[static_cast<size_t>(j)];
    ASSERT_TRUE(f.intrinsics.Contains(px)) << "corner " << j;
    const Vec2 g = tr.ImageToGrid(px);
    cells.insert({static_cast<int>(std::floor(g.x())), static_cast<int>(std::floor(g.y()))});
  }
  ASSERT_EQ(cells.size(), 8u);
}

class OraclePose : public ::testing::TestWithParam<ImageCase> {};

// Displacement, Heatmap, Distance and Disp.+Heatmap see keypoints exact up to
// float32 storage of the heads (about 1e-5 grid px): the pose is the ground
// truth to within 1e-6 rad and 1e-6 relative, the bound issue 4 sets for PnP on
// exact keypoints (measured: at most 1.3e-7 rad and 1.3e-7 over these 12
// frames; a 0.1 px keypoint error on these 100-300 px boxes gives ~1e-3).
TEST_P(OraclePose, DeterministicStrategiesRecoverTheGroundTruthPose) {
  const ImageCase c = GetParam();
  const auto tr = LetterboxTransform::Make(c.image_w, c.image_h, c.input_w, c.input_h, c.mode);
  double max_rot = 0.0, max_trans = 0.0;
  for (const FrameAnnotation& f : FramesFor(c)) {
    SCOPED_TRACE("frame " + std::to_string(f.frame_index));
    ExpectCornersInDistinctCells(f, tr);
    const Heads heads = EncodeOracle(f, tr);
    for (Strategy s :
         {Strategy::kDisplacement, Strategy::kHeatmap, Strategy::kDistance, Strategy::kDispHeatmap}) {
      SCOPED_TRACE(StrategyName(s));
      DecodeOptions opt;
      opt.strategy = s;
      const PoseError e = SolveAndCompare(f, heads, opt, 0);
      ASSERT_TRUE(e.ok) << e.message;
      EXPECT_LE(e.rotation_rad, 1e-6) << e.message;
      EXPECT_LE(e.translation_rel, 1e-6) << e.message;
      EXPECT_LE(e.dims_rel, 1e-5) << e.message;  // the scale head, float32
      max_rot = std::max(max_rot, e.rotation_rad);
      max_trans = std::max(max_trans, e.translation_rel);
    }
  }
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%.3g rad, %.3g", max_rot, max_trans);
  RecordProperty("max_rotation_and_translation_error", buf);
}

// Sampling (cpsim's seeded mixture, decoder.h): per vertex 20 draws, on average
// half from N(heatmap peak, s_h^2), s_h = the oracle Gaussian's spread
// (sigma = (2r+1)/6, clamped to [0.25, 4] cells), half from N(displacement
// point, s_d^2), s_d = 0.03 max(w, h). Both centres are exact, so the draws are
// unbiased noise around the true corner: the pose error is sampling noise.
// Checked over 16 sampling seeds:
//  - each seed's pose within 5 degrees and 5% of the distance (the per-vertex
//    mean of 20 draws is off by about s / sqrt(20), 1-4 px on these 100-300 px
//    boxes: about a degree);
//  - the errors are noise, not bias: the mean rotation deviation over the 16
//    seeds is at most 0.5 times the RMS per-seed deviation (for unbiased
//    errors it is about 1/sqrt(16) = 0.25 of it);
//  - the same seed gives the same pose, another seed another one.
TEST_P(OraclePose, SamplingRecoversTheGroundTruthPoseWithinItsSamplingNoise) {
  const ImageCase c = GetParam();
  const auto tr = LetterboxTransform::Make(c.image_w, c.image_h, c.input_w, c.input_h, c.mode);
  constexpr int kSeeds = 16;
  for (const FrameAnnotation& f : FramesFor(c)) {
    SCOPED_TRACE("frame " + std::to_string(f.frame_index));
    const Heads heads = EncodeOracle(f, tr);
    Vec3 mean_dev = Vec3::Zero();
    double sum_sq = 0.0, max_rot = 0.0, max_trans = 0.0;
    std::set<double> distinct;
    for (int seed = 0; seed < kSeeds; ++seed) {
      DecodeOptions opt;
      opt.strategy = Strategy::kSampling;
      opt.sampling_seed = static_cast<std::uint64_t>(seed);
      const PoseError e = SolveAndCompare(f, heads, opt, static_cast<std::uint64_t>(f.frame_index));
      ASSERT_TRUE(e.ok) << "seed " << seed << ": " << e.message;
      const PoseError again = SolveAndCompare(f, heads, opt, static_cast<std::uint64_t>(f.frame_index));
      EXPECT_EQ(e.rotation_rad, again.rotation_rad) << "seed " << seed;
      EXPECT_EQ(e.translation_rel, again.translation_rel) << "seed " << seed;
      EXPECT_LE(e.rotation_rad, 5.0 * M_PI / 180.0) << "seed " << seed << ": " << e.message;
      EXPECT_LE(e.translation_rel, 0.05) << "seed " << seed << ": " << e.message;
      mean_dev += e.rotation_deviation / kSeeds;
      sum_sq += e.rotation_deviation.squaredNorm();
      max_rot = std::max(max_rot, e.rotation_rad);
      max_trans = std::max(max_trans, e.translation_rel);
      distinct.insert(e.rotation_rad);
    }
    const double rms = std::sqrt(sum_sq / kSeeds);
    EXPECT_GT(rms, 0.0);                      // it is noisy: not the exact strategies' answer
    EXPECT_GE(distinct.size(), kSeeds - 1u);  // seeds give different draws
    EXPECT_LE(mean_dev.norm(), 0.5 * rms)
        << "bias: mean deviation " << mean_dev.norm() << " rad, RMS " << rms;
    RecordProperty("max_rotation_deg_" + std::to_string(f.frame_index), std::to_string(max_rot * 180 / M_PI));
    RecordProperty("max_translation_rel_" + std::to_string(f.frame_index), std::to_string(max_trans));
  }
}

INSTANTIATE_TEST_SUITE_P(ImagesAndPreprocessing, OraclePose, ::testing::ValuesIn(kCases),
                         [](const auto& info) { return CaseName(info.param); });

// The oracle pose is not the trivial answer: decoding stretched heads as if
// letterboxed (the NVIDIA port's defect, docs/reference.md, Defects item 6) moves the keypoints and the
// solved pose away from the ground truth.
TEST(OraclePoseNegative, WrongTransformGivesAWrongPose) {
  const ImageCase c{640, 480, 512, 512, ResizeMode::kStretch};
  const FrameAnnotation f = FramesFor(c)[0];
  Heads heads = EncodeOracle(f, LetterboxTransform::Make(640, 480, 512, 512, ResizeMode::kStretch));
  const PoseError right = SolveAndCompare(f, heads, DecodeOptions(), 0);
  heads.transform = LetterboxTransform::CenterPose(640, 480);
  const PoseError wrong = SolveAndCompare(f, heads, DecodeOptions(), 0);
  ASSERT_TRUE(right.ok && wrong.ok) << right.message << " / " << wrong.message;
  EXPECT_LE(right.rotation_rad, 1e-5);
  EXPECT_GT(wrong.rotation_rad + wrong.translation_rel,
            100 * (right.rotation_rad + right.translation_rel) + 0.01);
}

}  // namespace
}  // namespace cpsim
