#include "sim/dataset/export.h"

#include "pipeline/core/cuboid.h"
#include "pipeline/core/frames.h"

namespace cpsim::sim {
namespace {

OrderedJson QuatXyzw(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1.0;
  return OrderedJson::array({q.x(), q.y(), q.z(), q.w()});
}

std::string ObjectName(const ObjectAnnotation& o) { return o.category + "_" + std::to_string(o.instance_id); }

}  // namespace

OrderedJson ToCenterPoseJson(const FrameAnnotation& f) {
  const Intrinsics& k = f.intrinsics;
  const Mat4 projection = CenterPoseProjectionMatrix(k);
  // cam_gl_from_world = M * cam_cv_from_world.
  const Rigid3 cam_gl_from_world = GlFromCvPose(f.cam_from_world);
  const Rigid3 world_from_cam_gl = cam_gl_from_world.Inverse();
  OrderedJson j;
  OrderedJson camera;
  camera["width"] = k.width;
  camera["height"] = k.height;
  camera["camera_view_matrix"] = ToJson(cam_gl_from_world.ToMatrix4());
  camera["camera_projection_matrix"] = ToJson(projection);
  camera["location_world"] = ToJson(world_from_cam_gl.translation);
  camera["quaternion_world_xyzw"] = QuatXyzw(world_from_cam_gl.rotation);
  camera["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
  j["camera_data"] = camera;
  OrderedJson objects = OrderedJson::array();
  for (const auto& o : f.objects) {
    if (!o.is_target) continue;
    const Rigid3 gl = GlFromCvPose(o.cam_from_object);
    OrderedJson obj;
    const bool is_mug = o.category == "mug";
    obj["class"] = is_mug ? std::string("cup") : o.category;
    obj["name"] = ObjectName(o);
    obj["provenance"] = "cpsim";
    obj["location"] = ToJson(gl.translation);
    obj["quaternion_xyzw"] = QuatXyzw(gl.rotation);
    obj["projected_cuboid"] = ToJson(o.keypoints_2d);
    obj["scale"] = ToJson(o.dims);
    Keypoints3 kps_gl;
    for (int i = 0; i < kNumKeypoints; ++i) kps_gl[i] = GlFromCvPoint(o.keypoints_3d[i]);
    obj["keypoints_3d"] = ToJson(kps_gl);
    if (o.category == "cup" || is_mug) obj["mug"] = is_mug;
    if (o.category == "chair") obj["symmetric"] = o.symmetry.IsSymmetric();
    objects.push_back(obj);
  }
  j["objects"] = objects;
  j["AR_data"] = {{"plane_center", ToJson(GlFromCvPoint(f.ground_plane.point))},
                  {"plane_normal", ToJson(GlFromCvPoint(f.ground_plane.normal))}};
  return j;
}

OrderedJson DopeJsonFromAnnotation(const FrameAnnotation& f, const std::string& image_file) {
  const Intrinsics& k = f.intrinsics;
  const Rigid3 world_from_cam = f.cam_from_world.Inverse();
  OrderedJson j;
  OrderedJson camera;
  camera["width"] = k.width;
  camera["height"] = k.height;
  camera["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
  camera["location_worldframe"] = ToJson(world_from_cam.translation);
  camera["quaternion_xyzw_worldframe"] = QuatXyzw(world_from_cam.rotation);
  j["camera_data"] = camera;
  j["image"] = image_file;
  OrderedJson objects = OrderedJson::array();
  for (const auto& o : f.objects) {
    OrderedJson obj;
    obj["class"] = o.category;
    obj["name"] = ObjectName(o);
    obj["is_target"] = o.is_target;
    obj["visibility"] = o.visible_fraction;
    obj["location"] = ToJson(o.cam_from_object.translation);
    obj["quaternion_xyzw"] = QuatXyzw(o.cam_from_object.rotation);
    obj["scale"] = ToJson(o.dims);
    OrderedJson cuboid = OrderedJson::array(), projected = OrderedJson::array(), local = OrderedJson::array();
    const Keypoints3 local_kps = CuboidKeypoints(o.dims);
    for (int d = 0; d < kNumKeypoints; ++d) {
      const int i = kDopeFromObjectron[d];
      cuboid.push_back(ToJson(o.keypoints_3d[i]));
      projected.push_back(ToJson(o.keypoints_2d[i]));
      local.push_back(ToJson(local_kps[i]));
    }
    obj["keypoints_3d"] = cuboid;
    obj["projected_cuboid"] = projected;
    obj["local_cuboid"] = local;
    const Box2& b = o.bbox_modal;
    obj["bounding_box_minx_maxx_miny_maxy"] = OrderedJson::array({b.x_min, b.x_max, b.y_min, b.y_max});
    objects.push_back(obj);
  }
  j["objects"] = objects;
  return j;
}

std::vector<Keypoints3> ReadDopeKeypoints3d(const Json& dope, const JsonPath& at) {
  std::vector<Keypoints3> out;
  const Json& objects = Member(dope, "objects", at);
  for (size_t n = 0; n < objects.size(); ++n) {
    const JsonPath p = (at / "objects")[n] / "keypoints_3d";
    const Keypoints3 dope_order = GetKeypoints3(Member(objects[n], "keypoints_3d", (at / "objects")[n]), p);
    Keypoints3 kps;
    for (int d = 0; d < kNumKeypoints; ++d) kps[kDopeFromObjectron[d]] = dope_order[d];
    out.push_back(kps);
  }
  return out;
}

std::vector<Keypoints2> ReadDopeProjectedCuboid(const Json& dope, const JsonPath& at) {
  std::vector<Keypoints2> out;
  const Json& objects = Member(dope, "objects", at);
  for (size_t n = 0; n < objects.size(); ++n) {
    const JsonPath p = (at / "objects")[n] / "projected_cuboid";
    const Keypoints2 dope_order =
        GetKeypoints2(Member(objects[n], "projected_cuboid", (at / "objects")[n]), p);
    Keypoints2 kps;
    for (int d = 0; d < kNumKeypoints; ++d) kps[kDopeFromObjectron[d]] = dope_order[d];
    out.push_back(kps);
  }
  return out;
}

}  // namespace cpsim::sim
