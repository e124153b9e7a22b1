// Hand-built SceneInstance pieces and analytic references for the renderer
// tests (everything independent of the renderer's own code).
#pragma once

#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <string>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"
#include "pipeline/core/rigid3.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim::testing {

inline constexpr double kPi = std::numbers::pi;

// An empty scene: w x h pinhole with focal length f and principal point at
// (cx, cy), camera at the world origin looking along world +z with OpenCV axes
// (cam_from_world = identity), one grey Lambert material (albedo 0.5), black
// environment, no lights, 1 spp, no noise or blur.
inline SceneInstance EmptyScene(int w, int h, double f = 400.0, double cx = -1, double cy = -1) {
  SceneInstance s;
  s.scene_name = "render_test";
  s.seed = 1234;
  s.frame_index = 5;
  s.intrinsics.width = w;
  s.intrinsics.height = h;
  s.intrinsics.fx = s.intrinsics.fy = f;
  s.intrinsics.cx = cx < 0 ? 0.5 * (w - 1) : cx;
  s.intrinsics.cy = cy < 0 ? 0.5 * (h - 1) : cy;
  Material m;
  m.albedo = Vec3(0.5, 0.5, 0.5);
  s.materials.push_back(m);
  s.environment.type = Environment::Type::kUniform;
  s.environment.color = Vec3::Zero();
  s.settings.samples_per_pixel = 1;
  s.settings.shadows = true;
  s.settings.light_samples = 1;
  s.settings.exposure = 1.0;
  return s;
}

// A rectangle centred at `centre` whose normal (local +y) points along
// `normal`; half extents hx (along local x) and hz (along local z); the local
// x axis is the component of `x_hint` orthogonal to the normal.
inline Primitive Quad(const Vec3& centre, const Vec3& normal, const Vec3& x_hint, double hx, double hz,
                      int material = 0) {
  const Vec3 y = normal.normalized();
  const Vec3 x = (x_hint - x_hint.dot(y) * y).normalized();
  const Vec3 z = x.cross(y);
  Mat3 r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  Primitive p;
  p.type = Primitive::Type::kQuad;
  p.object_from_primitive = Rigid3(r, centre);
  p.half_extents = Vec3(hx, 0.0, hz);
  p.material_index = material;
  return p;
}

inline Primitive Box(const Vec3& half_extents, int material = 0) {
  Primitive p;
  p.type = Primitive::Type::kBox;
  p.half_extents = half_extents;
  p.material_index = material;
  return p;
}

inline ObjectInstance Object(int id, const Rigid3& world_from_object, const Primitive& part) {
  ObjectInstance o;
  o.category = "test";
  o.instance_id = id;
  o.world_from_object = world_from_object;
  o.parts.push_back(part);
  return o;
}

// Double-precision camera ray through image coordinate (x, y): origin and a
// direction with camera-frame z = 1 (so t is the depth).
struct Ray {
  Vec3 origin;
  Vec3 dir;
};
inline Ray PixelRay(const SceneInstance& s, double x, double y) {
  const Rigid3 world_from_cam = s.cam_from_world.Inverse();
  const Intrinsics& k = s.intrinsics;
  return {world_from_cam.translation,
          world_from_cam.rotation * Vec3((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0)};
}

// Ray-plane distance along dir (in units of dir); nullopt if parallel or behind.
inline std::optional<double> RayPlane(const Ray& r, const Vec3& point, const Vec3& normal) {
  const double den = normal.dot(r.dir);
  if (std::abs(den) < 1e-15) return std::nullopt;
  const double t = normal.dot(point - r.origin) / den;
  if (t <= 0) return std::nullopt;
  return t;
}

// Slab test against an oriented box (world_from_box, half extents). Returns the
// entry distance (units of dir) and, in *margin, t_exit - t_entry (how far the
// ray is from grazing an edge, in the same units).
inline std::optional<double> RayBox(const Ray& r, const Rigid3& world_from_box, const Vec3& half,
                                    double* margin) {
  const Rigid3 box_from_world = world_from_box.Inverse();
  const Vec3 o = box_from_world * r.origin;
  const Vec3 d = box_from_world.rotation * r.dir;
  double t0 = -std::numeric_limits<double>::infinity(), t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (std::abs(o[a]) > half[a]) return std::nullopt;
      continue;
    }
    double ta = (-half[a] - o[a]) / d[a], tb = (half[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (margin) *margin = t1 - t0;
  if (t1 < t0 || t1 <= 0) return std::nullopt;
  return t0 > 0 ? t0 : t1;
}

inline double LinearToSrgbRef(double v) {
  v = std::clamp(v, 0.0, 1.0);
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

}  // namespace cpsim::sim::testing
