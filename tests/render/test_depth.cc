// Depth and instance ids against analytic ray-plane and ray-box distances
// (docs/rendering.md, "Outputs"): depth is the camera-frame z of the first hit
// of the ray through the pixel centre, so with a direction of camera z = 1 it
// is the ray parameter t itself.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

using testing::EmptyScene;
using testing::PixelRay;

constexpr double kDepthTol = 1e-5;  // metres (float t at ~2 m has ~2e-7 of rounding)

TEST(Depth, ObliquePlaneMatchesRayPlaneEverywhere) {
  SceneInstance s = EmptyScene(96, 72, 90.0);
  const Vec3 eye(0.3, 1.2, -1.5);
  s.cam_from_world = Rigid3(LookRotation(Vec3(0, 0, 0.2) - eye, Vec3::UnitY()), eye).Inverse();
  const Vec3 n = Vec3(0.2, 1.0, 0.1).normalized();
  const Vec3 p0(0.0, 0.0, 0.0);
  // 4 m x 4 m: a table-top scale plane (depths 1 to 4 m); vertices of a much
  // larger plane are themselves float-rounded by more than the tolerance.
  s.background.push_back(testing::Quad(p0, n, Vec3::UnitX(), 2.0, 2.0));
  const RenderedFrame f = RenderScene(s).Render();
  double worst = 0.0, max_depth = 0.0;
  int compared = 0;
  const Mat3 r_wq = s.background[0].object_from_primitive.RotationMatrix();
  for (int y = 0; y < s.intrinsics.height; ++y) {
    for (int x = 0; x < s.intrinsics.width; ++x) {
      const auto ray = PixelRay(s, x, y);
      auto t = testing::RayPlane(ray, p0, n);
      const float d = f.depth[f.PixelIndex(x, y)];
      if (t) {
        // Inside the 4 m x 4 m rectangle? Skip rays within 1e-4 m of its border.
        const Vec3 local = r_wq.transpose() * (ray.origin + *t * ray.dir - p0);
        const double inside = 2.0 - std::max(std::abs(local.x()), std::abs(local.z()));
        if (std::abs(inside) < 1e-4) continue;
        if (inside < 0) t.reset();
      }
      if (!t) {
        EXPECT_TRUE(std::isinf(d)) << x << "," << y;
        continue;
      }
      max_depth = std::max(max_depth, *t);
      ASSERT_TRUE(std::isfinite(d)) << "pixel " << x << "," << y << " missed the plane";
      worst = std::max(worst, std::abs(d - *t));
      EXPECT_EQ(f.instance_id[f.PixelIndex(x, y)], 0u);
      ++compared;
    }
  }
  EXPECT_GT(compared, 3000);
  EXPECT_LE(worst, kDepthTol) << "largest depth error " << worst << " m";
  std::printf("plane: %d pixels, depth up to %.2f m, largest depth error %.3g m\n", compared, max_depth,
              worst);
}

TEST(Depth, RotatedBoxMatchesSlabTest) {
  SceneInstance s = EmptyScene(160, 120, 200.0);
  const Rigid3 world_from_box(AxisAngle(Vec3(1, 2, 3).normalized(), 0.7), Vec3(0.05, -0.02, 1.4));
  const Vec3 half(0.2, 0.15, 0.25);
  s.objects.push_back(testing::Object(7, world_from_box, testing::Box(half)));
  const RenderedFrame f = RenderScene(s).Render();
  double worst = 0.0;
  int hits = 0, misses = 0, skipped = 0;
  for (int y = 0; y < s.intrinsics.height; ++y) {
    for (int x = 0; x < s.intrinsics.width; ++x) {
      double margin = 0.0;
      const auto t = testing::RayBox(PixelRay(s, x, y), world_from_box, half, &margin);
      const size_t i = f.PixelIndex(x, y);
      // Rays within 1e-6 (in t units) of grazing an edge could go either way in float.
      if (std::abs(margin) < 1e-6) {
        ++skipped;
        continue;
      }
      if (t) {
        ++hits;
        ASSERT_EQ(f.instance_id[i], 7u) << x << "," << y;
        worst = std::max(worst, std::abs(f.depth[i] - *t));
      } else {
        ++misses;
        ASSERT_EQ(f.instance_id[i], 0u) << x << "," << y;
        ASSERT_TRUE(std::isinf(f.depth[i])) << x << "," << y;
      }
    }
  }
  EXPECT_GT(hits, 2000);
  EXPECT_GT(misses, 2000);
  EXPECT_LT(skipped, 5);
  EXPECT_LE(worst, kDepthTol) << "largest depth error " << worst << " m";
  // The visible count is the number of pixels whose id is the box.
  EXPECT_NEAR(static_cast<double>(f.visible_pixels[0]), hits, skipped);
  std::printf("box: %d hit pixels, largest depth error %.3g m\n", hits, worst);
}

TEST(Depth, NormalsAreCameraFrameAndFaceTheCamera) {
  // A sphere in front of an oblique plane; camera rotated so that camera and
  // world frames differ.
  SceneInstance s = EmptyScene(80, 60, 80.0);
  const Vec3 eye(0.2, -0.1, -0.3);
  s.cam_from_world = Rigid3(LookRotation(Vec3(0, 0, 1.5) - eye, Vec3(0.1, -1, 0)), eye).Inverse();
  const Vec3 centre(0.05, 0.02, 1.5);
  const double r = 0.3;
  Primitive ball;
  ball.type = Primitive::Type::kSphere;
  ball.radius = r;
  s.objects.push_back(testing::Object(2, Rigid3(AxisAngle(Vec3::UnitX(), 0.4), centre), ball));
  const Vec3 plane_n = Vec3(0.3, 0.2, -1).normalized();  // faces the camera
  s.background.push_back(
      testing::Quad(Vec3(0, 0, 2.5), -plane_n, Vec3::UnitX(), 4, 4));  // normal away: two-sided
  s.settings.write_normals = true;
  const RenderedFrame f = RenderScene(s).Render();
  const Mat3 r_cw = s.cam_from_world.RotationMatrix();
  // On a sphere the vertex normals are (v - c)/r, linear in the position, so the
  // barycentric interpolation at a hit point p of a triangle is parallel to
  // p - c: the normalised shading normal is the radial direction at p, up to
  // float rounding (1e-5 rad allows for the rounding of the depth used for p).
  double worst_sphere = 0, worst_plane = 0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      const size_t i = f.PixelIndex(x, y);
      const Vec3 n(f.normals[3 * i], f.normals[3 * i + 1], f.normals[3 * i + 2]);
      const testing::Ray ray = PixelRay(s, x, y);
      if (f.instance_id[i] == 2) {
        const Vec3 p = ray.origin + static_cast<double>(f.depth[i]) * ray.dir;
        const Vec3 truth = r_cw * (p - centre).normalized();
        // atan2 of |cross| and dot: acos near 1 would turn 1e-7 of rounding into 4e-4 rad.
        worst_sphere = std::max(worst_sphere, std::atan2(n.cross(truth).norm(), n.dot(truth)));
      } else if (std::isfinite(f.depth[i])) {
        // The plane's normal points away from the camera: the output faces the camera.
        worst_plane = std::max(worst_plane, (n - r_cw * plane_n).norm());
      }
      EXPECT_NEAR(n.norm(), std::isfinite(f.depth[i]) ? 1.0 : 0.0, 1e-5);
      if (std::isfinite(f.depth[i])) {
        EXPECT_LT(n.dot(r_cw * ray.dir), 0.0) << "normal faces away";
      }
    }
  }
  EXPECT_LT(worst_sphere, 1e-5);
  EXPECT_LT(worst_plane, 1e-6);
  std::printf("normals: sphere within %.2g rad, plane within %.2g\n", worst_sphere, worst_plane);
}

TEST(Depth, CameraRayHasUnitCameraZ) {
  SceneInstance s = EmptyScene(32, 24, 50.0);
  const Vec3 eye(1, 2, 3);
  s.cam_from_world = Rigid3(LookRotation(Vec3(-1, -1, 0.5), Vec3::UnitY()), eye).Inverse();
  s.background.push_back(testing::Quad(Vec3::Zero(), Vec3::UnitY(), Vec3::UnitX(), 50, 50));
  const RenderScene rs(s);
  Vec3 o, d;
  rs.CameraRay(3.25, 17.5, &o, &d);
  EXPECT_LT((o - eye).norm(), 1e-12);
  EXPECT_NEAR((s.cam_from_world.rotation * d).z(), 1.0, 1e-12);
  // The ray through the principal point is the optical axis.
  rs.CameraRay(s.intrinsics.cx, s.intrinsics.cy, &o, &d);
  EXPECT_LT((d.normalized() - Vec3(-1, -1, 0.5).normalized()).norm(), 1e-12);
}

}  // namespace
}  // namespace cpsim::sim
