// Scale recovery (docs/reference.md#scale): height, ground plane, depth, ground truth; failures;
// ApplyScale keeps every projection.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/core/annotation.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/random.h"
#include "pipeline/pose/pnp.h"
#include "pipeline/pose/scale.h"
#include "tests/pose/pose_test_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

using testing::CornerPoints;
using testing::RandomRelativeDims;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// A box resting on the ground plane y = 0 of a world (y up), seen by a camera
// at height 0.4..2 m looking down at it from 1..4 m away. `face_down` picks which
// face touches the ground (0 = bottom, as objects stand; else lying on a side).
struct GroundScene {
  Box3 box_cam;      // metric, camera frame
  Plane ground_cam;  // camera frame, normal = world up
  Rigid3 cam_from_world;
};

GroundScene MakeGroundScene(Rng& rng, const Vec3& dims, int face_down) {
  GroundScene g;
  // Object orientation in the world: yaw, optionally tipped onto a side face.
  Eigen::Quaterniond tip = Eigen::Quaterniond::Identity();
  if (face_down == 1) tip = AxisAngle(Vec3::UnitZ(), M_PI / 2);
  if (face_down == 2) tip = AxisAngle(Vec3::UnitX(), -M_PI / 2);
  const Eigen::Quaterniond world_rot = AxisAngle(Vec3::UnitY(), rng.Uniform(0, 2 * M_PI)) * tip;
  // Height of the box centre above the ground: half its extent along world y.
  const Vec3 up_in_obj = world_rot.conjugate() * Vec3::UnitY();
  const double half_extent = 0.5 * (dims.array() * up_in_obj.array().abs()).sum();
  const Vec3 centre_world(rng.Uniform(-0.3, 0.3), half_extent, rng.Uniform(-0.3, 0.3));
  const Rigid3 world_from_object(world_rot, centre_world);
  // Camera: on a circle around the object, looking at it.
  const double dist = rng.Uniform(1.0, 4.0) * dims.maxCoeff();
  const double az = rng.Uniform(0, 2 * M_PI);
  const Vec3 eye(centre_world.x() + dist * std::cos(az),
                 rng.Uniform(0.4, 2.0) * dims.maxCoeff() + 2 * half_extent,
                 centre_world.z() + dist * std::sin(az));
  const Mat3 world_from_cam_r = LookRotation(centre_world - eye, Vec3::UnitY());
  const Rigid3 world_from_cam(world_from_cam_r, eye);
  g.cam_from_world = world_from_cam.Inverse();
  g.box_cam = Box3{g.cam_from_world * world_from_object, dims};
  g.ground_cam.point = g.cam_from_world * Vec3::Zero();
  g.ground_cam.normal = g.cam_from_world.rotation * Vec3::UnitY();
  return g;
}

// The unit-height PoseResult PnP gives for exact keypoints of a metric box.
PoseResult UnitPose(const Box3& box_cam, const Intrinsics& k) {
  const Keypoints2 px = ProjectKeypoints(k, box_cam.Keypoints());
  PoseResult r = SolvePnp(CornerPoints(px), ListVertexIndices(8), RelativeDims(box_cam.dims), k);
  CPSIM_CHECK(r.ok(), "test setup: PnP failed: " + r.ToString());
  return r;
}

// A pose built directly (no PnP) for failure cases.
PoseResult DirectPose(const Box3& box_cam, const Intrinsics& k) {
  PoseResult r;
  r.cam_from_object = box_cam.target_from_box;
  r.dims = box_cam.dims;
  std::vector<Vec2> none;
  FinishPoseResult(k, none, {}, false, &r);
  return r;
}

// ---- Height ----

TEST(ScaleHeight, RecoversTheTrueFactor) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  for (int i = 0; i < 20; ++i) {
    Rng rng(SeedFor(30, "test_scale_height", {static_cast<std::uint64_t>(i)}));
    const double h = rng.Uniform(0.05, 2.0);
    const testing::SyntheticBox s = testing::RandomBox(rng, k, RandomRelativeDims(rng), h);
    const PoseResult pose = UnitPose(s.box, k);
    const ScaleResult r = ScaleFromHeight(pose, h);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_EQ(r.method, "height");
    EXPECT_NEAR(r.factor / h, 1.0, 1e-9);
    // The scaled pose is the metric ground truth.
    const PoseResult m = ApplyScale(pose, r);
    EXPECT_TRUE(
        testing::PosesNear(m.cam_from_object, s.box.target_from_box, 1e-6, 1e-6 * s.kps_cam[0].norm()));
    EXPECT_TRUE(testing::VecNear(m.dims, s.box.dims, 1e-9));
  }
}

TEST(ScaleHeight, Failures) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(31, "test_scale_height_fail"));
  const PoseResult pose = UnitPose(testing::RandomBox(rng, k, Vec3::Ones(), 1.0).box, k);
  for (double h : {0.0, -1.0, kNaN, kInf}) {
    const ScaleResult r = ScaleFromHeight(pose, h);
    EXPECT_FALSE(r.ok()) << h;
    EXPECT_EQ(r.factor, 1.0);
    EXPECT_NE(r.message, "ok");
    EXPECT_EQ(r.status, ScaleStatus::kInvalidInput);
  }
  EXPECT_FALSE(ScaleFromHeight(PoseFailure(PoseStatus::kTooFewPoints, "x"), 1.0).ok());
}

// ---- Ground plane ----

TEST(ScalePlane, RecoversTheTrueFactorForBoxesOnThePlane) {
  // 300 scenes, upright and tipped boxes: factor = true height within 1e-9
  // relative, the 4 per-corner factors agree, and the flipped normal gives the same.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  double max_err = 0.0;
  for (int i = 0; i < 300; ++i) {
    Rng rng(SeedFor(32, "test_scale_plane", {static_cast<std::uint64_t>(i)}));
    const Vec3 dims = RandomRelativeDims(rng) * rng.Uniform(0.05, 1.5);
    const GroundScene g = MakeGroundScene(rng, dims, i % 3);
    // The unit-height pose, built exactly (PnP's accuracy is tested elsewhere).
    PoseResult pose = DirectPose(
        Box3{Rigid3(g.box_cam.target_from_box.rotation, g.box_cam.target_from_box.translation / dims.y()),
             RelativeDims(dims)},
        k);
    ASSERT_TRUE(pose.ok()) << pose.ToString();
    const ScaleResult r = ScaleFromGroundPlane(pose, g.ground_cam);
    ASSERT_TRUE(r.ok()) << r.message;
    max_err = std::max(max_err, std::abs(r.factor / dims.y() - 1.0));
    ASSERT_EQ(r.corner_factors.size(), 4u);
    EXPECT_NEAR(r.corner_factor_spread, 1.0, 1e-9);
    Plane flipped = g.ground_cam;
    flipped.normal = -flipped.normal * 3.0;  // any length, either orientation
    const ScaleResult rf = ScaleFromGroundPlane(pose, flipped);
    ASSERT_TRUE(rf.ok()) << rf.message;
    EXPECT_NEAR(rf.factor / r.factor, 1.0, 1e-12);
  }
  EXPECT_LT(max_err, 1e-9);
  std::printf("plane scale, 300 scenes: max relative error %.3g\n", max_err);
}

TEST(ScalePlane, EndToEndFromExactKeypoints) {
  // Projection -> PnP (true relative dims) -> plane scale -> metric pose = truth.
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  for (int i = 0; i < 50; ++i) {
    Rng rng(SeedFor(33, "test_scale_plane_e2e", {static_cast<std::uint64_t>(i)}));
    const Vec3 dims = RandomRelativeDims(rng) * rng.Uniform(0.1, 1.0);
    const GroundScene g = MakeGroundScene(rng, dims, 0);
    const PoseResult pose = UnitPose(g.box_cam, k);
    const ScaleResult r = ScaleFromGroundPlane(pose, g.ground_cam);
    ASSERT_TRUE(r.ok()) << r.message;
    const PoseResult m = ApplyScale(pose, r);
    EXPECT_TRUE(testing::PosesNear(m.cam_from_object, g.box_cam.target_from_box, 1e-6,
                                   1e-6 * g.box_cam.target_from_box.translation.norm()));
    EXPECT_TRUE(testing::VecNear(m.dims, dims, 1e-6 * dims.maxCoeff()));
  }
}

TEST(ScalePlane, FailureCases) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  // A box whose bottom face is at the camera's height (y = 0, y down): the rays
  // to its bottom corners are parallel to the horizontal plane y = 1.
  const Box3 level{Rigid3(AxisAngle(Vec3::UnitY(), 0.3), Vec3(0.1, -0.5, 3.0)), Vec3(0.8, 1.0, 0.6)};
  const PoseResult pose = DirectPose(level, k);
  ASSERT_TRUE(pose.ok());
  Plane floor;
  floor.point = Vec3(0, 1, 0);
  floor.normal = Vec3(0, -1, 0);
  const ScaleResult parallel = ScaleFromGroundPlane(pose, floor);
  EXPECT_FALSE(parallel.ok());
  EXPECT_NE(parallel.message.find("parallel"), std::string::npos) << parallel.message;
  EXPECT_EQ(parallel.status, ScaleStatus::kDegenerate);
  // Nearly parallel (bottom 1e-9 below the camera's height) also fails.
  const Box3 almost{Rigid3(level.target_from_box.rotation, Vec3(0.1, -0.5 + 1e-9, 3.0)), level.dims};
  EXPECT_FALSE(ScaleFromGroundPlane(DirectPose(almost, k), floor).ok());

  // A box standing 1 m below the camera: fine with the floor...
  const Box3 below{Rigid3(AxisAngle(Vec3::UnitY(), 0.3), Vec3(0.1, 0.5, 3.0)), Vec3(0.8, 1.0, 0.6)};
  const PoseResult pb = DirectPose(below, k);
  const ScaleResult ok = ScaleFromGroundPlane(pb, floor);
  ASSERT_TRUE(ok.ok()) << ok.message;
  EXPECT_NEAR(ok.factor, 1.0, 1e-12);
  // ... but a plane behind the camera (z = -1) is never reached by the rays.
  Plane behind;
  behind.point = Vec3(0, 0, -1);
  behind.normal = Vec3(0, 0, 1);
  const ScaleResult rb = ScaleFromGroundPlane(pb, behind);
  EXPECT_FALSE(rb.ok());
  EXPECT_NE(rb.message.find("behind"), std::string::npos) << rb.message;
  // A ceiling above the camera: the object cannot rest on it.
  Plane ceiling;
  ceiling.point = Vec3(0, -2, 0);
  ceiling.normal = Vec3(0, 1, 0);
  EXPECT_FALSE(ScaleFromGroundPlane(pb, ceiling).ok());
  // The camera in the plane.
  Plane through;
  through.point = Vec3(1, 0, 0);
  through.normal = Vec3(0, 1, 0);
  const ScaleResult rt = ScaleFromGroundPlane(pb, through);
  EXPECT_FALSE(rt.ok());
  EXPECT_NE(rt.message.find("in the plane"), std::string::npos) << rt.message;
  // Bad plane values, failed pose.
  Plane zero = floor;
  zero.normal = Vec3::Zero();
  EXPECT_FALSE(ScaleFromGroundPlane(pb, zero).ok());
  Plane nan = floor;
  nan.point.x() = kNaN;
  EXPECT_FALSE(ScaleFromGroundPlane(pb, nan).ok());
  EXPECT_FALSE(ScaleFromGroundPlane(PoseFailure(PoseStatus::kSolverFailed, "x"), floor).ok());
  for (const ScaleResult& r : {parallel, rb, rt}) EXPECT_EQ(r.factor, 1.0);
}

// ---- Depth ----

// Independent analytic depth of a metric box: intersect the pixel ray with each
// face plane and keep the nearest hit inside its face rectangle (the library
// uses a slab test). Returns +inf for no hit.
double BoxDepth(const Box3& box, const Intrinsics& k, int col, int row) {
  const Vec3 d = k.Unproject(Vec2(col, row));
  const Mat3 r = box.target_from_box.RotationMatrix();
  const Vec3& t = box.target_from_box.translation;
  double best = kInf;
  for (int a = 0; a < 3; ++a) {
    for (double sgn : {-1.0, 1.0}) {
      const Vec3 n = sgn * r.col(a);
      const Vec3 p0 = t + 0.5 * box.dims[a] * n;
      const double den = n.dot(d);
      if (std::abs(den) < 1e-15) continue;
      const double s = n.dot(p0) / den;
      if (!(s > 0)) continue;
      const Vec3 local = r.transpose() * (s * d - t);
      bool inside = true;
      for (int b = 0; b < 3; ++b) {
        if (b != a && std::abs(local[b]) > 0.5 * box.dims[b] + 1e-12) inside = false;
      }
      if (inside) best = std::min(best, s * d.z());
    }
  }
  return best;
}

// Depth image of `box` in front of a wall at `wall_m`; returns the object pixels' indices.
std::vector<float> RenderBox(const Box3& box, const Intrinsics& k, double wall_m,
                             std::vector<size_t>* object_pixels) {
  std::vector<float> depth(static_cast<size_t>(k.width) * k.height, static_cast<float>(wall_m));
  for (int row = 0; row < k.height; ++row) {
    for (int col = 0; col < k.width; ++col) {
      const double z = BoxDepth(box, k, col, row);
      if (std::isfinite(z)) {
        const size_t idx = static_cast<size_t>(row) * k.width + col;
        depth[idx] = static_cast<float>(z);
        if (object_pixels) object_pixels->push_back(idx);
      }
    }
  }
  return depth;
}

Intrinsics SmallCamera() {
  // A small image keeps the per-pixel test fast (160 x 120).
  Intrinsics k;
  k.fx = 180;
  k.fy = 180;
  k.cx = 79.5;
  k.cy = 59.5;
  k.width = 160;
  k.height = 120;
  return k;
}

TEST(ScaleDepth, ExactBoxWithBackgroundAroundIt) {
  const Intrinsics k = SmallCamera();
  for (int i = 0; i < 10; ++i) {
    Rng rng(SeedFor(34, "test_scale_depth", {static_cast<std::uint64_t>(i)}));
    const double h = rng.Uniform(0.1, 1.0);
    const testing::SyntheticBox s = testing::RandomBox(rng, k, RandomRelativeDims(rng), h, 2.0, 4.0);
    std::vector<size_t> obj;
    const std::vector<float> depth = RenderBox(s.box, k, 50.0 * h, &obj);
    const PoseResult pose = UnitPose(s.box, k);
    const ScaleResult r = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()});
    ASSERT_TRUE(r.ok()) << r.message;
    // float32 depth: relative precision 6e-8; tolerance 1e-6.
    EXPECT_NEAR(r.factor / h, 1.0, 1e-6);
    EXPECT_EQ(r.method, "depth");
    // The model's silhouette is the object's (same box): the supports agree to
    // within the pixels whose centres graze the silhouette boundary.
    EXPECT_NEAR(static_cast<double>(r.support_pixels), static_cast<double>(obj.size()),
                0.02 * obj.size() + 4);
    EXPECT_EQ(r.valid_pixels, r.support_pixels);
    EXPECT_GE(r.inlier_pixels, r.valid_pixels - 4);
  }
}

TEST(ScaleDepth, RobustToBackgroundOccludersAndHoles) {
  // Inside the silhouette: 30% of the pixels show the background (50 heights
  // away), 10% an occluder at half the depth, 10% no measurement (0 or NaN).
  // The clean pixels are 56% of the valid ones, so the median is exact (1e-6).
  const Intrinsics k = SmallCamera();
  for (int i = 0; i < 10; ++i) {
    Rng rng(SeedFor(35, "test_scale_depth_robust", {static_cast<std::uint64_t>(i)}));
    const double h = rng.Uniform(0.1, 1.0);
    const testing::SyntheticBox s = testing::RandomBox(rng, k, RandomRelativeDims(rng), h, 2.0, 4.0);
    std::vector<size_t> obj;
    std::vector<float> depth = RenderBox(s.box, k, 50.0 * h, &obj);
    for (size_t idx : obj) {
      const double u = rng.Uniform();
      if (u < 0.3)
        depth[idx] = static_cast<float>(50.0 * h);
      else if (u < 0.4)
        depth[idx] *= 0.5f;
      else if (u < 0.45)
        depth[idx] = 0.0f;
      else if (u < 0.5)
        depth[idx] = std::numeric_limits<float>::quiet_NaN();
    }
    const PoseResult pose = UnitPose(s.box, k);
    const ScaleResult r = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()});
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_NEAR(r.factor / h, 1.0, 1e-6);
    EXPECT_LT(r.valid_pixels, r.support_pixels);
  }
}

TEST(ScaleDepth, ObjectSmallerThanItsBoxBiasesUpwardWithinBound) {
  // A vertical cylinder inscribed in its cuboid (a bottle/cup shape): pixels of
  // the box's silhouette outside the cylinder see the background, and the
  // cylinder's surface lies behind the box's front face, so every clean ratio is
  // >= the true factor and <= z_exit / z_entry times it. Stated tolerance: the
  // estimate lies in [s, 1.06 s] for boxes 3..5 heights away (bias observed ~1-3%).
  const Intrinsics k = SmallCamera();
  for (int i = 0; i < 10; ++i) {
    Rng rng(SeedFor(36, "test_scale_depth_cylinder", {static_cast<std::uint64_t>(i)}));
    const double h = rng.Uniform(0.1, 1.0);
    const double diameter = rng.Uniform(0.4, 1.0);
    const Vec3 rel(diameter, 1.0, diameter);
    // Upright-ish: the cylinder axis (object y) near the image's vertical.
    Rng rng_box(SeedFor(36, "test_scale_depth_cylinder_box", {static_cast<std::uint64_t>(i)}));
    testing::SyntheticBox s = testing::RandomBox(rng_box, k, rel, h, 3.0, 5.0);
    s.box.target_from_box.rotation =
        AxisAngle(Vec3::UnitX(), rng.Uniform(-0.5, 0.5)) * AxisAngle(Vec3::UnitY(), rng.Uniform(0, 6.28));
    const Mat3 rot = s.box.target_from_box.RotationMatrix();
    const Vec3& t = s.box.target_from_box.translation;
    const double radius = 0.5 * diameter * h;
    std::vector<float> depth(static_cast<size_t>(k.width) * k.height, static_cast<float>(50.0 * h));
    for (int row = 0; row < k.height; ++row) {
      for (int col = 0; col < k.width; ++col) {
        // Ray x = s d against the cylinder x^2 + z^2 = r^2, |y| <= h/2 (object frame).
        const Vec3 d = rot.transpose() * k.Unproject(Vec2(col, row));
        const Vec3 o = -(rot.transpose() * t);
        const double a = d.x() * d.x() + d.z() * d.z();
        const double b = 2 * (o.x() * d.x() + o.z() * d.z());
        const double c = o.x() * o.x() + o.z() * o.z() - radius * radius;
        const double disc = b * b - 4 * a * c;
        if (disc < 0 || a < 1e-18) continue;
        double best = kInf;
        const double s1 = (-b - std::sqrt(disc)) / (2 * a);
        if (s1 > 0 && std::abs(o.y() + s1 * d.y()) <= 0.5 * h) best = s1;
        // Caps y = +-h/2.
        for (double cap : {-0.5 * h, 0.5 * h}) {
          if (std::abs(d.y()) < 1e-15) continue;
          const double sc = (cap - o.y()) / d.y();
          const Vec3 p = o + sc * d;
          if (sc > 0 && p.x() * p.x() + p.z() * p.z() <= radius * radius) best = std::min(best, sc);
        }
        if (std::isfinite(best)) depth[static_cast<size_t>(row) * k.width + col] = static_cast<float>(best);
      }
    }
    const PoseResult pose = UnitPose(s.box, k);
    const ScaleResult r = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()});
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_GE(r.factor / h, 1.0 - 1e-6);
    EXPECT_LE(r.factor / h, 1.06);
    std::printf("cylinder in its box: depth factor / true = %.4f (inliers %lld of %lld)\n", r.factor / h,
                r.inlier_pixels, r.valid_pixels);
  }
}

TEST(ScaleDepth, FailureCases) {
  const Intrinsics k = SmallCamera();
  Rng rng(SeedFor(37, "test_scale_depth_fail"));
  const testing::SyntheticBox s = testing::RandomBox(rng, k, Vec3::Ones(), 0.5, 2.0, 3.0);
  const std::vector<float> depth = RenderBox(s.box, k, 25.0, nullptr);
  const PoseResult pose = UnitPose(s.box, k);
  ASSERT_TRUE(ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()}).ok());
  // Missing depth.
  const ScaleResult missing = ScaleFromDepth(pose, k, DepthImageView{});
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.message.find("no depth"), std::string::npos) << missing.message;
  EXPECT_EQ(missing.status, ScaleStatus::kNoDepth);
  // Wrong size.
  EXPECT_FALSE(ScaleFromDepth(pose, k, DepthImageView{k.width / 2, k.height, depth.data()}).ok());
  // An object that covers no pixel: entirely outside the image.
  const Box3 off{Rigid3(Eigen::Quaterniond::Identity(), Vec3(20.0, 0.0, 3.0)), Vec3::Ones()};
  const PoseResult off_pose = DirectPose(off, k);
  ASSERT_TRUE(off_pose.ok());
  const ScaleResult none = ScaleFromDepth(off_pose, k, DepthImageView{k.width, k.height, depth.data()});
  EXPECT_FALSE(none.ok());
  EXPECT_NE(none.message.find("covers no pixel"), std::string::npos) << none.message;
  EXPECT_EQ(none.status, ScaleStatus::kNoSupport);
  // ... partly inside the bounds but the silhouette misses every pixel centre: a
  // tiny box between pixel centres.
  const Vec3 between = k.Unproject(Vec2(40.5, 30.5)) * 3.0;
  const Box3 tiny{Rigid3(Eigen::Quaterniond::Identity(), between), Vec3::Constant(1e-4)};
  const ScaleResult t =
      ScaleFromDepth(DirectPose(tiny, k), k, DepthImageView{k.width, k.height, depth.data()});
  EXPECT_FALSE(t.ok());
  // On the image, but every depth value is missing.
  const std::vector<float> holes(depth.size(), std::numeric_limits<float>::quiet_NaN());
  const ScaleResult h = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, holes.data()});
  EXPECT_FALSE(h.ok());
  EXPECT_EQ(h.valid_pixels, 0);
  EXPECT_GT(h.support_pixels, 0);
  // Depth disagreeing with the model almost everywhere (random values).
  std::vector<float> noise(depth.size());
  for (float& v : noise) v = static_cast<float>(rng.Uniform(0.1, 100.0));
  EXPECT_FALSE(ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, noise.data()}).ok());
  // Failed pose; invalid options.
  EXPECT_FALSE(ScaleFromDepth(PoseFailure(PoseStatus::kBehindCamera, "x"), k,
                              DepthImageView{k.width, k.height, depth.data()})
                   .ok());
  DepthScaleOptions bad;
  bad.quantile = 1.5;
  EXPECT_THROW(ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()}, bad), InputError);
  for (const ScaleResult& r : {missing, none, t, h}) EXPECT_EQ(r.factor, 1.0);
}

TEST(ScaleDepth, StrideSubsamplesConsistently) {
  const Intrinsics k = SmallCamera();
  Rng rng(SeedFor(38, "test_scale_depth_stride"));
  const testing::SyntheticBox s = testing::RandomBox(rng, k, Vec3(1.5, 1, 0.7), 0.4, 2.0, 3.0);
  const std::vector<float> depth = RenderBox(s.box, k, 20.0, nullptr);
  const PoseResult pose = UnitPose(s.box, k);
  DepthScaleOptions o;
  o.stride = 3;
  const ScaleResult full = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()});
  const ScaleResult sub = ScaleFromDepth(pose, k, DepthImageView{k.width, k.height, depth.data()}, o);
  ASSERT_TRUE(full.ok() && sub.ok());
  EXPECT_NEAR(sub.factor / full.factor, 1.0, 1e-6);
  EXPECT_NEAR(static_cast<double>(sub.support_pixels) * 9.0, static_cast<double>(full.support_pixels),
              0.2 * full.support_pixels);
}

// ---- Ground truth ----

TEST(ScaleGroundTruth, BothModesRecoverTheTrueFactor) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  for (int i = 0; i < 20; ++i) {
    Rng rng(SeedFor(39, "test_scale_gt", {static_cast<std::uint64_t>(i)}));
    const double h = rng.Uniform(0.05, 2.0);
    const testing::SyntheticBox s = testing::RandomBox(rng, k, RandomRelativeDims(rng), h);
    ObjectAnnotation gt;
    gt.cam_from_object = s.box.target_from_box;
    gt.dims = s.box.dims;
    const PoseResult pose = UnitPose(s.box, k);
    const ScaleResult rh = ScaleFromGroundTruth(pose, gt, GtScaleMode::kHeight);
    const ScaleResult rz = ScaleFromGroundTruth(pose, gt, GtScaleMode::kCentreDepth);
    ASSERT_TRUE(rh.ok() && rz.ok());
    EXPECT_EQ(rh.method, "gt_height");
    EXPECT_EQ(rz.method, "gt_centre_depth");
    EXPECT_NEAR(rh.factor / h, 1.0, 1e-9);
    EXPECT_NEAR(rz.factor / h, 1.0, 1e-9);
  }
  // The modes differ when the predicted relative dims are wrong: centre depth
  // puts the centre at the true depth, height gives the true height.
  Rng rng(SeedFor(40, "test_scale_gt_wrong_dims"));
  const testing::SyntheticBox s = testing::RandomBox(rng, k, Vec3(1, 1, 1), 0.5);
  const PoseResult wrong = SolvePnp(CornerPoints(s.kps_px), ListVertexIndices(8), Vec3(1.3, 1, 0.8), k);
  ASSERT_TRUE(wrong.ok());
  ObjectAnnotation gt;
  gt.cam_from_object = s.box.target_from_box;
  gt.dims = s.box.dims;
  const PoseResult by_depth = ApplyScale(wrong, ScaleFromGroundTruth(wrong, gt, GtScaleMode::kCentreDepth));
  const PoseResult by_height = ApplyScale(wrong, ScaleFromGroundTruth(wrong, gt, GtScaleMode::kHeight));
  EXPECT_NEAR(by_depth.cam_from_object.translation.z(), s.box.target_from_box.translation.z(), 1e-12);
  EXPECT_NEAR(by_height.dims.y(), 0.5, 1e-12);
}

TEST(ScaleGroundTruth, Failures) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(41, "test_scale_gt_fail"));
  const PoseResult pose = UnitPose(testing::RandomBox(rng, k, Vec3::Ones(), 1.0).box, k);
  ObjectAnnotation gt;
  gt.dims = Vec3(1, 0, 1);
  EXPECT_FALSE(ScaleFromGroundTruth(pose, gt, GtScaleMode::kHeight).ok());
  gt.cam_from_object.translation = Vec3(0, 0, -2);
  EXPECT_FALSE(ScaleFromGroundTruth(pose, gt, GtScaleMode::kCentreDepth).ok());
  gt.cam_from_object.translation = Vec3(0, 0, kNaN);
  EXPECT_FALSE(ScaleFromGroundTruth(pose, gt, GtScaleMode::kCentreDepth).ok());
  gt = ObjectAnnotation();
  gt.cam_from_object.translation = Vec3(0, 0, 2);
  EXPECT_FALSE(ScaleFromGroundTruth(PoseFailure(PoseStatus::kPostCheck, "x"), gt).ok());
}

// ---- ApplyScale ----

TEST(ApplyScale, KeepsEveryProjectionAndScalesEverythingMetric) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(42, "test_apply_scale"));
  const testing::SyntheticBox s = testing::RandomBox(rng, k, RandomRelativeDims(rng), 1.0);
  std::vector<Vec2> pts = CornerPoints(s.kps_px);
  for (Vec2& p : pts) p += Vec2(rng.Normal(), rng.Normal());
  const PoseResult pose = SolvePnp(pts, ListVertexIndices(8), RelativeDims(s.box.dims), k);
  ASSERT_TRUE(pose.ok());
  for (double f : {1e-3, 0.37, 2.5, 1e4}) {
    const PoseResult m = ApplyScale(pose, f);
    EXPECT_EQ(RotationAngle(m.cam_from_object.rotation, pose.cam_from_object.rotation), 0.0);
    EXPECT_TRUE(
        testing::VecNear(m.cam_from_object.translation, f * pose.cam_from_object.translation, 1e-12 * f));
    EXPECT_TRUE(testing::VecNear(m.dims, f * pose.dims, 1e-12 * f));
    EXPECT_EQ(m.scale_factor, f);
    EXPECT_EQ(m.rms_reprojection_error_px, pose.rms_reprojection_error_px);
    // Independent check of the invariance: project the scaled 3D keypoints again,
    // and rebuild them from the scaled pose.
    const Keypoints2 again = ProjectKeypoints(k, m.keypoints_cam);
    const Keypoints3 rebuilt = Box3{m.cam_from_object, m.dims}.Keypoints();
    for (int i = 0; i < kNumKeypoints; ++i) {
      EXPECT_TRUE(testing::VecNear(again[i], pose.keypoints_px[i], 1e-9));
      EXPECT_TRUE(testing::VecNear(rebuilt[i], m.keypoints_cam[i], 1e-9 * f));
    }
    // Composition: applying f then 1/f returns the pose.
    const PoseResult back = ApplyScale(m, 1.0 / f);
    EXPECT_NEAR(back.scale_factor, 1.0, 1e-15);
    EXPECT_TRUE(testing::VecNear(back.cam_from_object.translation, pose.cam_from_object.translation, 1e-12));
  }
  // Failed pose and failed scale leave the pose unchanged.
  const PoseResult failed = PoseFailure(PoseStatus::kTooFewPoints, "x");
  EXPECT_EQ(ApplyScale(failed, 3.0).scale_factor, 1.0);
  ScaleResult no;
  EXPECT_FALSE(no.ok());
  EXPECT_EQ(no.status, ScaleStatus::kNotRun);
  EXPECT_EQ(ApplyScale(pose, no).scale_factor, 1.0);
}

// ---- The result type ----

TEST(ScaleResult, StatusMessageAndToString) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  Rng rng(SeedFor(32, "test_scale_result"));
  const PoseResult pose = UnitPose(testing::RandomBox(rng, k, Vec3::Ones(), 1.0).box, k);
  const ScaleResult ok = ScaleFromHeight(pose, 0.5);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.status, ScaleStatus::kOk);
  EXPECT_EQ(ok.message, "ok");
  EXPECT_EQ(ok.ToString().rfind("ScaleResult(status=ok, method=height, factor=", 0), 0u) << ok.ToString();
  // A factor beyond kMaxScaleFactor: out of range, with the message the predictions keep.
  const ScaleResult huge = ScaleFromHeight(pose, 1e300);
  EXPECT_EQ(huge.status, ScaleStatus::kOutOfRange);
  EXPECT_EQ(huge.factor, 1.0);
  EXPECT_EQ(huge.message.rfind("the factor ", 0), 0u) << huge.message;
  EXPECT_NE(huge.message.find(" is not positive, finite and at most 1e+06"), std::string::npos)
      << huge.message;
  EXPECT_NE(huge.ToString().find("status=out_of_range"), std::string::npos) << huge.ToString();
  const ScaleResult failed = ScaleFromHeight(PoseFailure(PoseStatus::kTooFewPoints, "x"), 1.0);
  EXPECT_EQ(failed.status, ScaleStatus::kPoseNotOk);
  EXPECT_EQ(failed.message, "pose not ok (too_few_points)");
  EXPECT_EQ(ScaleStatusName(ScaleStatus::kNotRun), "not_run");
  EXPECT_EQ(ScaleStatusName(ScaleStatus::kDepthDisagrees), "depth_disagrees");
  EXPECT_EQ(ScaleResult().ToString(),
            "ScaleResult(status=not_run, method=none, factor=1, message='not_run')");
}

}  // namespace
}  // namespace cpsim
