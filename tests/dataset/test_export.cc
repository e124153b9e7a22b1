// Exports: CenterPose's own projection rule recovers projected_cuboid; the DOPE
// layout round-trips to the Objectron-order keypoints.
#include <gtest/gtest.h>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/frames.h"
#include "sim/dataset/export.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {
namespace {

FrameAnnotation MakeFrame() {
  FrameAnnotation f;
  f.intrinsics = Intrinsics::ObjectronPortrait();
  // A camera 1.2 m from the world origin, looking down at it.
  const Vec3 eye(0.4, 0.7, -0.9);
  const Mat3 world_from_cam_r = LookRotation(-eye, Vec3::UnitY());
  f.cam_from_world = Rigid3(world_from_cam_r, eye).Inverse();
  f.ground_plane =
      Plane{f.cam_from_world * Vec3::Zero(), (f.cam_from_world.rotation * Vec3::UnitY()).normalized()};
  for (int n = 0; n < 2; ++n) {
    ObjectAnnotation o;
    o.category = n == 0 ? "mug" : "chair";
    o.instance_id = n + 1;
    o.dims = n == 0 ? Vec3(0.12, 0.1, 0.09) : Vec3(0.5, 0.9, 0.55);
    o.relative_dims = RelativeDims(o.dims);
    const Rigid3 world_from_object(AxisAngle(Vec3::UnitY(), 0.3 + n), Vec3(0.2 * n, o.dims.y() / 2, 0.1 * n));
    o.cam_from_object = f.cam_from_world * world_from_object;
    o.keypoints_3d = TransformKeypoints(o.cam_from_object, CuboidKeypoints(o.dims));
    o.keypoints_2d = ProjectKeypoints(f.intrinsics, o.keypoints_3d);
    f.objects.push_back(o);
  }
  return f;
}

TEST(CenterPoseExport, ProjectionRuleRecoversProjectedCuboid) {
  const FrameAnnotation f = MakeFrame();
  const Json j = Json::parse(ToCenterPoseJson(f).dump());
  const JsonPath at("export");
  const Json& cam = Member(j, "camera_data", at);
  const Mat4 p = GetMat4(Member(cam, "camera_projection_matrix", at), at / "camera_projection_matrix");
  const int w = static_cast<int>(cam["width"].get<int>());
  const int h = static_cast<int>(cam["height"].get<int>());
  ASSERT_EQ(j["objects"].size(), 2u);
  for (size_t n = 0; n < 2; ++n) {
    const Json& o = j["objects"][n];
    const Keypoints3 kps = GetKeypoints3(o["keypoints_3d"], at / "keypoints_3d");
    const Keypoints2 projected = GetKeypoints2(o["projected_cuboid"], at / "projected_cuboid");
    for (int i = 0; i < 9; ++i) {
      // CenterPose's rule (docs/reference.md#camera-frames) applied to its own fields.
      const Vec2 uv = CenterPoseProject(p, kps[i], w, h);
      EXPECT_TRUE(testing::VecNear(uv, projected[i], 1e-3)) << "object " << n << " keypoint " << i;
      EXPECT_TRUE(testing::VecNear(projected[i], f.objects[n].keypoints_2d[i], 1e-9));
      EXPECT_LT(kps[i].z(), 0.0);  // visible points have z < 0 in the OpenGL frame
    }
    // location / quaternion_xyzw reproduce keypoints_3d from the unit cuboid times scale.
    const auto q = o["quaternion_xyzw"];
    const Rigid3 gl(
        Eigen::Quaterniond(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(), q[2].get<double>()),
        GetVec3(o["location"], at));
    const Keypoints3 model = CuboidKeypoints(GetVec3(o["scale"], at));
    for (int i = 0; i < 9; ++i) EXPECT_TRUE(testing::VecNear(gl * model[i], kps[i], 1e-12));
  }
  // Mugs are Objectron cups with the mug flag; chairs carry a JSON boolean.
  EXPECT_EQ(j["objects"][0]["class"], "cup");
  EXPECT_EQ(j["objects"][0]["mug"], true);
  EXPECT_TRUE(j["objects"][1]["symmetric"].is_boolean());
  // The view matrix maps the world origin (on the plane) to plane_center.
  const Mat4 view = GetMat4(cam["camera_view_matrix"], at);
  const Vec3 plane_center = GetVec3(j["AR_data"]["plane_center"], at);
  EXPECT_TRUE(testing::VecNear((view * Eigen::Vector4d(0, 0, 0, 1)).head<3>(), plane_center, 1e-12));
  // location_world is the camera centre in the world.
  EXPECT_TRUE(testing::VecNear(GetVec3(cam["location_world"], at), Vec3(0.4, 0.7, -0.9), 1e-12));
}

TEST(DopeExport, RoundTripToObjectronOrder) {
  const FrameAnnotation f = MakeFrame();
  const Json j = Json::parse(DopeJsonFromAnnotation(f, "000000.png").dump());
  const auto kps3 = ReadDopeKeypoints3d(j, JsonPath("dope"));
  const auto kps2 = ReadDopeProjectedCuboid(j, JsonPath("dope"));
  ASSERT_EQ(kps3.size(), 2u);
  for (size_t n = 0; n < 2; ++n) {
    for (int i = 0; i < 9; ++i) {
      EXPECT_TRUE(testing::VecNear(kps3[n][i], f.objects[n].keypoints_3d[i], 1e-12));
      EXPECT_TRUE(testing::VecNear(kps2[n][i], f.objects[n].keypoints_2d[i], 1e-12));
    }
  }
  // DOPE's first corner is front-top-right (+x, +y, +z) and the last entry the centroid.
  const Keypoints3 local = GetKeypoints3(j["objects"][0]["local_cuboid"], JsonPath("dope"));
  const Vec3 d = f.objects[0].dims / 2;
  EXPECT_TRUE(testing::VecNear(local[0], Vec3(d.x(), d.y(), d.z()), 1e-15));
  EXPECT_TRUE(testing::VecNear(local[2], Vec3(-d.x(), -d.y(), d.z()), 1e-15));
  EXPECT_TRUE(testing::VecNear(local[6], Vec3(-d.x(), -d.y(), -d.z()), 1e-15));
  EXPECT_TRUE(testing::VecNear(local[8], Vec3::Zero(), 0.0));
}

}  // namespace
}  // namespace cpsim::sim
