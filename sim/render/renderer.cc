#include "sim/render/renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include <embree3/rtcore.h>

#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/random.h"
#include "sim/render/embree_device.h"
#include "sim/render/sampling.h"
#include "sim/render/texture.h"

namespace cpsim::sim {
namespace {

using V3f = Eigen::Vector3f;
constexpr int kLanes = 16;  // rays per packet: a 4 x 4 pixel block
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kPiF = std::numbers::pi_v<float>;
constexpr float kInvPiF = 1.0f / std::numbers::pi_v<float>;
// RenderAlone regions below this many pixels are traced on one thread.
constexpr long long kAloneParallelPixels = 1 << 15;

// Geometry of one primitive, shared with Embree (vertex and index buffers) and
// read back when shading a hit.
struct GeomData {
  std::vector<float> vertices;         // instance frame (object, or world for the background), xyz, +1 pad
  std::vector<std::uint32_t> indices;  // 3 per triangle
  // Per triangle, everything a hit reads, in one place (one cache line).
  struct Tri {
    std::uint32_t v[3];  // vertex indices
    V3f normal;          // unit face normal, instance frame
    SurfacePart part;
  };
  std::vector<Tri> tris;
  std::vector<V3f> normals;          // instance frame, per vertex; empty = flat
  std::vector<V3f> local;            // primitive-local positions (textures)
  std::vector<Eigen::Vector2f> uvs;  // mesh uvs or empty
  Eigen::AlignedBox3f bounds;        // analytic local bounds
  int material = 0;
};

struct InstanceData {
  RTCScene scene = nullptr;  // the instance's own scene, in its frame
  RTCScene solo = nullptr;   // top-level scene holding only this instance (objects only)
  Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();      // world_from_instance
  Eigen::Matrix3f cam_rotation = Eigen::Matrix3f::Identity();  // cam_from_instance
  std::uint32_t instance_id = 0;
  int object_index = -1;  // -1 for the background
  std::vector<GeomData> geoms;
  // The corners of the bounding box of the instance's geometry (its own
  // frame, from Embree), in the camera frame: what culls pixel blocks that no
  // pixel-centre ray of which can hit it (RenderScene::Impl::MayShow).
  enum class Bounds { kEmpty, kBox, kUnknown } bounds = Bounds::kUnknown;
  std::array<Vec3, 8> cam_corners;
};

struct LightData {
  Light::Type type = Light::Type::kDirectional;
  V3f radiance = V3f::Zero();
  // Directional: unit direction towards the light, cone and estimator scale.
  V3f to_light = V3f::UnitY();
  V3f t = V3f::UnitX(), b = V3f::UnitZ();
  float cos_max = 1.0f;
  float cone_scale = 1.0f;  // 2 / (1 + cos_max): keeps E the irradiance facing the light
  bool soft = false;
  // Point: position, radius. Area: corner, edges, unit normal, area.
  V3f position = V3f::Zero();
  float radius = 0.0f;
  V3f edge_u = V3f::Zero(), edge_v = V3f::Zero(), normal = V3f::UnitY();
  float area = 0.0f;
};

// Shading state of one packet of camera samples, structure of arrays (the
// per-lane loops over these vectorise).
struct ShadeState {
  alignas(64) float hit[kLanes];                            // 1 where a surface is shaded, else 0
  alignas(64) float px[kLanes], py[kLanes], pz[kLanes];     // hit point, world
  alignas(64) float ngx[kLanes], ngy[kLanes], ngz[kLanes];  // unit geometric normal, facing the ray
  alignas(64) float nsx[kLanes], nsy[kLanes], nsz[kLanes];  // unit shading normal, same side
  alignas(64) float wox[kLanes], woy[kLanes], woz[kLanes];  // unit direction to the viewer
  alignas(64) float ar[kLanes], ag[kLanes], ab[kLanes];     // albedo
  alignas(64) float kd[kLanes], ks[kLanes], shin[kLanes], cut[kLanes];  // material
  bool any_specular = false;
  int hits = 0;
};

// One light (or environment) sample for every lane.
struct LightSample {
  alignas(64) int active[kLanes];  // -1 where the sample contributes (Embree valid mask), else 0
  alignas(64) float wx[kLanes], wy[kLanes], wz[kLanes];  // unit direction to the light
  alignas(64) float tfar[kLanes];                        // shadow-ray length
  alignas(64) float er[kLanes], eg[kLanes], eb[kLanes];  // irradiance times cos(theta_i)
  alignas(64) float cr[kLanes], cg[kLanes], cb[kLanes];  // radiance contribution if unoccluded
  alignas(64) float u1[kLanes], u2[kLanes];              // random numbers
};

// Per-pixel accumulated radiance of a packet.
struct Accum {
  alignas(64) float r[kLanes], g[kLanes], b[kLanes];
};

void InitRayHit1(RTCRayHit& rh, const V3f& org, const V3f& dir, float tfar) {
  rh.ray.org_x = org.x();
  rh.ray.org_y = org.y();
  rh.ray.org_z = org.z();
  rh.ray.dir_x = dir.x();
  rh.ray.dir_y = dir.y();
  rh.ray.dir_z = dir.z();
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = tfar;
  rh.ray.time = 0.0f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.Ng_x = rh.hit.Ng_y = rh.hit.Ng_z = 0.0f;
  rh.hit.u = rh.hit.v = 0.0f;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

// r * v without Eigen's out-of-line product kernel.
inline V3f Rotate(const Eigen::Matrix3f& r, const V3f& v) {
  return {r(0, 0) * v.x() + r(0, 1) * v.y() + r(0, 2) * v.z(),
          r(1, 0) * v.x() + r(1, 1) * v.y() + r(1, 2) * v.z(),
          r(2, 0) * v.x() + r(2, 1) * v.y() + r(2, 2) * v.z()};
}

// Unit vector (one square root, one division).
V3f Normalized(const V3f& v) { return v * (1.0f / std::sqrt(v.squaredNorm())); }

// Per-pixel seed: SeedFor(seed, purpose, {frame_index}) once per frame, then
// mixed with the pixel coordinates (Mix64 is a bijective avalanche mix, so
// distinct pixels get decorrelated streams; docs/reliability.md, "Determinism").
inline std::uint64_t PixelSeed(std::uint64_t frame_seed, int x, int y) {
  const std::uint64_t xy =
      (static_cast<std::uint64_t>(static_cast<std::uint32_t>(y)) << 32) | static_cast<std::uint32_t>(x);
  return Mix64(frame_seed ^ Mix64(xy));
}

// The per-pixel generators of one packet: lane l draws from
// Rng(PixelSeed(frame_seed, x, y)), side by side on the stack (Rng's seeding
// and NextU32 are inline, so the per-lane draws cost no call).
using LaneRngs = std::array<Rng, kLanes>;
template <size_t... I>
LaneRngs UnseededLaneRngs(std::index_sequence<I...>) {
  return {{((void)I, Rng(0))...}};  // placeholders: every lane is seeded before use
}

// The shading data of one light.
LightData MakeLightData(const Light& l) {
  LightData d;
  d.type = l.type;
  d.radiance = l.radiance.cast<float>();
  switch (l.type) {
    case Light::Type::kDirectional:
      d.to_light = (-l.direction.normalized()).cast<float>();
      OrthonormalBasis(d.to_light, &d.t, &d.b);
      d.soft = l.angular_radius > 0.0;
      d.cos_max = static_cast<float>(std::cos(l.angular_radius));
      d.cone_scale = static_cast<float>(2.0 / (1.0 + std::cos(l.angular_radius)));
      break;
    case Light::Type::kPoint:
      d.position = l.position.cast<float>();
      d.radius = static_cast<float>(l.radius);
      d.soft = l.radius > 0.0;
      break;
    case Light::Type::kArea: {
      d.position = l.position.cast<float>();
      d.edge_u = l.edge_u.cast<float>();
      d.edge_v = l.edge_v.cast<float>();
      const Vec3 c = l.edge_u.cross(l.edge_v);
      d.normal = c.normalized().cast<float>();
      d.area = static_cast<float>(c.norm());
      d.soft = true;
      break;
    }
  }
  return d;
}

// The geometry of one tessellated primitive: vertices and normals in the
// instance frame (object_from_primitive applied), the per-triangle data, and
// the uvs and primitive-local positions (textures), moved out of `mesh`.
void FillGeomData(const Primitive& prim, TessellatedMesh& mesh, GeomData& g) {
  g.material = prim.material_index;
  g.bounds = mesh.local_bounds.cast<float>();
  g.uvs = std::move(mesh.uvs);
  const Eigen::Matrix3d r = prim.object_from_primitive.RotationMatrix();
  const Vec3& t = prim.object_from_primitive.translation;
  const size_t nv = mesh.positions.size();
  g.vertices.resize(3 * nv + 1, 0.0f);  // +1: Embree reads vertices with 16-byte loads
  for (size_t v = 0; v < nv; ++v) {
    const Vec3 p = r * mesh.positions[v].cast<double>() + t;
    g.vertices[3 * v] = static_cast<float>(p.x());
    g.vertices[3 * v + 1] = static_cast<float>(p.y());
    g.vertices[3 * v + 2] = static_cast<float>(p.z());
  }
  g.normals.reserve(mesh.normals.size());
  for (const V3f& n : mesh.normals) g.normals.push_back((r * n.cast<double>()).normalized().cast<float>());
  g.local = std::move(mesh.positions);
  g.indices.resize(3 * mesh.triangles.size());
  g.tris.resize(mesh.triangles.size());
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (int c = 0; c < 3; ++c) g.indices[3 * f + c] = g.tris[f].v[c] = mesh.triangles[f][c];
    g.tris[f].part = mesh.parts[f];
    // Face normal from the instance-frame float vertices Embree intersects.
    auto vtx = [&](int c) {
      const std::uint32_t i = mesh.triangles[f][c];
      return Vec3(g.vertices[3 * i], g.vertices[3 * i + 1], g.vertices[3 * i + 2]);
    };
    const Vec3 n = (vtx(1) - vtx(0)).cross(vtx(2) - vtx(0));
    const double len = n.norm();
    g.tris[f].normal = len > 0.0 ? V3f((n / len).cast<float>()) : V3f(V3f::UnitY());
  }
}

// Directional light (SampleLight): uniform in the cone of a soft light's sun
// disc, else its one direction; no shadow-ray limit.
void SampleDirectional(const LightData& light, LightSample& ls, float* scale, int* ok) {
  if (light.soft) {
    // Uniform in the cone of the sun disc.
    for (int l = 0; l < kLanes; ++l) {
      const float ct = 1.0f - ls.u1[l] * (1.0f - light.cos_max);
      const float stheta = std::sqrt(std::max(0.0f, 1.0f - ct * ct));
      float sp, cp;
      SinCos2Pi(ls.u2[l], &sp, &cp);
      ls.wx[l] = light.t.x() * (stheta * cp) + light.b.x() * (stheta * sp) + light.to_light.x() * ct;
      ls.wy[l] = light.t.y() * (stheta * cp) + light.b.y() * (stheta * sp) + light.to_light.y() * ct;
      ls.wz[l] = light.t.z() * (stheta * cp) + light.b.z() * (stheta * sp) + light.to_light.z() * ct;
      ls.tfar[l] = kInf;
      scale[l] = light.cone_scale;
      ok[l] = 1;
    }
  } else {
    for (int l = 0; l < kLanes; ++l) {
      ls.wx[l] = light.to_light.x();
      ls.wy[l] = light.to_light.y();
      ls.wz[l] = light.to_light.z();
      ls.tfar[l] = kInf;
      scale[l] = 1.0f;
      ok[l] = 1;
    }
  }
}

// Point light (SampleLight): towards its centre, and for a soft (spherical)
// light uniform in the cone the sphere subtends.
void SamplePoint(const LightData& light, const ShadeState& st, float bias, LightSample& ls, float* scale,
                 int* ok) {
  const float r = light.radius;
  for (int l = 0; l < kLanes; ++l) {
    const float tx = light.position.x() - st.px[l];
    const float ty = light.position.y() - st.py[l];
    const float tz = light.position.z() - st.pz[l];
    const float d2 = tx * tx + ty * ty + tz * tz;
    const float d = std::sqrt(d2);
    const float inv_d = d > 0.0f ? 1.0f / d : 0.0f;
    const float ax = tx * inv_d, ay = ty * inv_d, az = d > 0.0f ? tz * inv_d : 1.0f;
    ok[l] = d > 0.0f ? 1 : 0;
    // Point light (or inside a spherical one): E = I cos / d^2.
    ls.wx[l] = ax;
    ls.wy[l] = ay;
    ls.wz[l] = az;
    ls.tfar[l] = d - r - bias;
    scale[l] = 1.0f / std::max(d2, std::max(r * r, 1e-30f));
  }
  if (light.soft) {
    for (int l = 0; l < kLanes; ++l) {
      // Uniform sampling of the cone subtended by the sphere. Emitted
      // radiance L = I / (pi r^2); estimator L * solid angle * cos(theta_i).
      const float ax = ls.wx[l], ay = ls.wy[l], az = ls.wz[l];
      const float d2 = 1.0f / scale[l] > r * r ? 1.0f / scale[l] : r * r;
      const float d = std::sqrt(d2);
      const bool outside = d > r * 1.0001f;
      const float sin2 = std::min(1.0f, r * r / d2);
      const float cos_max = std::sqrt(std::max(0.0f, 1.0f - sin2));
      const float one_minus_cos = sin2 / (1.0f + cos_max);
      // Orthonormal basis about the axis (Duff et al. 2017).
      const float sign = std::copysign(1.0f, az);
      const float a = -1.0f / (sign + az);
      const float c = ax * ay * a;
      const float t0x = 1.0f + sign * ax * ax * a, t0y = sign * c, t0z = -sign * ax;
      const float b0x = c, b0y = sign + ay * ay * a, b0z = -ay;
      const float ct = 1.0f - ls.u1[l] * one_minus_cos;
      const float stheta = std::sqrt(std::max(0.0f, 1.0f - ct * ct));
      float sp, cp;
      SinCos2Pi(ls.u2[l], &sp, &cp);
      const float proj = d * ct;
      const float disc = r * r - (d2 - proj * proj);
      ls.wx[l] = outside ? t0x * (stheta * cp) + b0x * (stheta * sp) + ax * ct : ax;
      ls.wy[l] = outside ? t0y * (stheta * cp) + b0y * (stheta * sp) + ay * ct : ay;
      ls.wz[l] = outside ? t0z * (stheta * cp) + b0z * (stheta * sp) + az * ct : az;
      ls.tfar[l] = outside ? proj - std::sqrt(std::max(0.0f, disc)) - bias : ls.tfar[l];
      scale[l] = outside ? 2.0f * one_minus_cos / (r * r) : scale[l];  // solid angle / (pi r^2)
    }
  }
}

// Area light (SampleLight): the point (u1, u2) of the parallelogram; lanes
// behind its emitting side get ok = 0.
void SampleArea(const LightData& light, const ShadeState& st, float bias, LightSample& ls, float* scale,
                int* ok) {
  for (int l = 0; l < kLanes; ++l) {
    const float tx =
        light.position.x() + ls.u1[l] * light.edge_u.x() + ls.u2[l] * light.edge_v.x() - st.px[l];
    const float ty =
        light.position.y() + ls.u1[l] * light.edge_u.y() + ls.u2[l] * light.edge_v.y() - st.py[l];
    const float tz =
        light.position.z() + ls.u1[l] * light.edge_u.z() + ls.u2[l] * light.edge_v.z() - st.pz[l];
    const float d2 = tx * tx + ty * ty + tz * tz;
    const float d = std::sqrt(d2);
    const float inv_d = d > 0.0f ? 1.0f / d : 0.0f;
    const float wx = tx * inv_d, wy = ty * inv_d, wz = d > 0.0f ? tz * inv_d : 1.0f;
    const float cos_l = -(light.normal.x() * wx + light.normal.y() * wy + light.normal.z() * wz);
    ok[l] = static_cast<int>(d > 0.0f) & static_cast<int>(cos_l > 0.0f);
    ls.wx[l] = wx;
    ls.wy[l] = wy;
    ls.wz[l] = wz;
    ls.tfar[l] = d - bias;
    scale[l] = d > 0.0f ? std::max(0.0f, cos_l) * light.area / std::max(d2, 1e-30f) : 0.0f;
  }
}

// Harmless shading values for lane l, which hit nothing: they keep the vector
// loops free of NaN.
void ClearLane(int l, ShadeState& st) {
  st.px[l] = st.py[l] = st.pz[l] = 0.0f;
  st.ngx[l] = st.ngy[l] = st.nsx[l] = st.nsy[l] = 0.0f;
  st.ngz[l] = st.nsz[l] = 1.0f;
  st.ar[l] = st.ag[l] = st.ab[l] = 0.0f;
  st.ks[l] = 0.0f;
  st.shin[l] = 1.0f;
  st.cut[l] = 2.0f;
}

// Normalise, orient (two-sided: the side the ray arrives from), view vector.
void OrientLanes(const RTCRayHit16& rh, ShadeState& st) {
  for (int l = 0; l < kLanes; ++l) {
    const float dx = rh.ray.dir_x[l], dy = rh.ray.dir_y[l], dz = rh.ray.dir_z[l];
    const float inv_d = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
    st.wox[l] = -dx * inv_d;
    st.woy[l] = -dy * inv_d;
    st.woz[l] = -dz * inv_d;
    const float flip = (st.ngx[l] * dx + st.ngy[l] * dy + st.ngz[l] * dz) > 0.0f ? -1.0f : 1.0f;
    float n2 = st.nsx[l] * st.nsx[l] + st.nsy[l] * st.nsy[l] + st.nsz[l] * st.nsz[l];
    n2 = n2 > 1e-30f ? n2 : 1.0f;  // a degenerate interpolated normal stays finite
    const float inv_n = flip / std::sqrt(n2);
    st.nsx[l] *= inv_n;
    st.nsy[l] *= inv_n;
    st.nsz[l] *= inv_n;
    st.ngx[l] *= flip;
    st.ngy[l] *= flip;
    st.ngz[l] *= flip;
    st.kd[l] = 1.0f - st.ks[l];
  }
}

}  // namespace

struct RenderScene::Impl {
  SceneInstance scene;
  RenderOptions options;
  std::vector<InstanceData> instances;  // objects 0..n-1, then the background
  RTCScene top = nullptr;
  std::vector<MaterialSampler> materials;
  std::unique_ptr<EnvironmentSampler> environment;
  std::vector<LightData> lights;
  SceneGeometryStats geometry_stats;
  // Camera (float copies for ray generation).
  Eigen::Matrix3f world_from_cam_r;
  Eigen::Matrix3f cam_from_world_r;
  V3f cam_origin;
  float fx = 1, fy = 1, cx = 0, cy = 0;
  int width = 0, height = 0;

  ~Impl() {
    for (auto& inst : instances) {
      if (inst.solo) rtcReleaseScene(inst.solo);
      if (inst.scene) rtcReleaseScene(inst.scene);
    }
    if (top) rtcReleaseScene(top);
  }

  void Build();
  void InitCamera();
  void BuildInstance(RTCDevice device, int i);
  void AddGeometry(RTCDevice device, const Primitive& prim, size_t j, InstanceData& inst);
  void SetCameraCorners(InstanceData& inst, const Rigid3& world_from_instance) const;
  RTCScene NewScene(RTCDevice device) const;

  // Initialises every field of a packet of camera rays through image
  // coordinates (x[l], y[l]): origin at the camera centre, world direction
  // world_from_cam * ((x - cx)/fx, (y - cy)/fy, 1) (camera z = 1, so t is depth).
  void FillCameraRays(const float* x, const float* y, RTCRayHit16& rh) const {
    const Eigen::Matrix3f& r = world_from_cam_r;
    const float r00 = r(0, 0), r01 = r(0, 1), r02 = r(0, 2), r10 = r(1, 0), r11 = r(1, 1), r12 = r(1, 2),
                r20 = r(2, 0), r21 = r(2, 1), r22 = r(2, 2);
    const float ox = cam_origin.x(), oy = cam_origin.y(), oz = cam_origin.z();
    for (int l = 0; l < kLanes; ++l) {
      const float cx_l = (x[l] - cx) / fx;
      const float cy_l = (y[l] - cy) / fy;
      rh.ray.org_x[l] = ox;
      rh.ray.org_y[l] = oy;
      rh.ray.org_z[l] = oz;
      rh.ray.dir_x[l] = r00 * cx_l + r01 * cy_l + r02;
      rh.ray.dir_y[l] = r10 * cx_l + r11 * cy_l + r12;
      rh.ray.dir_z[l] = r20 * cx_l + r21 * cy_l + r22;
      rh.ray.tnear[l] = 0.0f;
      rh.ray.tfar[l] = kInf;
      rh.ray.time[l] = 0.0f;
      rh.ray.mask[l] = 0xFFFFFFFFu;
      rh.ray.id[l] = static_cast<unsigned>(l);
      rh.ray.flags[l] = 0;
      rh.hit.u[l] = rh.hit.v[l] = 0.0f;
      rh.hit.Ng_x[l] = rh.hit.Ng_y[l] = rh.hit.Ng_z[l] = 0.0f;
      rh.hit.primID[l] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
    }
  }

  void Intersect(RTCScene s, const int* valid, RTCRayHit16& rh, bool coherent) const;
  void Occluded(RTCScene s, const int* valid, RTCRay16& r) const;
  // Unit shading normal (world, facing the ray) of a hit.
  V3f ShadingNormal(unsigned inst_id, unsigned geom_id, unsigned prim_id, float u, float v,
                    const V3f& dir) const;
  void Gather(const int* valid, const RTCRayHit16& rh, ShadeState& st, Accum& acc) const;
  void GatherHit(int l, const RTCRayHit16& rh, ShadeState& st) const;
  void SampleLight(const LightData& light, const ShadeState& st, LightSample& ls) const;
  void SampleEnvironment(const ShadeState& st, LightSample& ls) const;
  void AddContribution(const ShadeState& st, float weight, LightSample& ls, Accum& acc,
                       RenderStats& stats) const;
  void ShadeSample(const int* valid, const RTCRayHit16& rh, LaneRngs& rngs, Accum& acc,
                   RenderStats& stats) const;
  // Camera-sample patterns for one frame (see "Anti-aliasing" in docs/rendering.md).
  struct PatternTable {
    int bits = 0;           // 2^bits patterns
    std::vector<float> xy;  // pattern p: xy[2 spp p + 2 s], xy[2 spp p + 2 s + 1]
  };
  PatternTable MakePatterns() const;
  // One 4 x 4 block of pixels of a tile (lane l: pixel (px[l], py[l])).
  struct PixelBlock {
    alignas(64) int valid[kLanes];  // -1 for a pixel inside the tile, else 0 (Embree valid mask)
    int px[kLanes], py[kLanes];
  };
  V3f CameraNormal(const InstanceData& inst, const RTCRayHit16& rh, int l, float sx, float sy) const;
  void TraceBlockCentres(const PixelBlock& b, RenderedFrame& frame, long long* tile_counts,
                         RenderStats& stats) const;
  void ShadeBlock(const PixelBlock& b, const PatternTable& patterns, std::uint64_t frame_seed, float* pattern,
                  LaneRngs& rngs, float* linear, const RenderedFrame& frame, RenderStats& stats) const;
  // False only when no pixel-centre ray through a pixel of [x0, x1] x [y0, y1]
  // (inclusive pixel indices, pixel centres at integer coordinates) can hit
  // the instance: its bounding box lies outside the cone of those rays (one
  // pixel of slack). Conservative, so culling with it changes no result.
  bool MayShow(const InstanceData& inst, int x0, int x1, int y0, int y1) const;
  // counts: NumObjects() visible-pixel counters of this tile. shown: when not
  // null (RenderOptions::object_pixels_only), only the 4 x 4 blocks that one
  // of these objects MayShow are traced.
  void RenderTile(long long tile, const PatternTable& patterns, const std::vector<int>* shown, float* linear,
                  RenderedFrame& frame, long long* counts, RenderStats& stats) const;
  // linear: 3 floats per pixel.
  void Finish(const float* linear, RenderedFrame& frame) const;
  HitResult Hit1(RTCScene s, const Vec3& origin, const Vec3& direction, double t_max) const;
  // RenderAlone's rows of blocks.
  void TraceAloneRow(const InstanceData& inst, const PixelRegion& region, int by, AloneResult& r) const;
};

// ---------------------------------------------------------------------------
// Options

void RenderOptions::Check() const {
  if (threads < 0 || threads > 4096) {
    throw InputError("RenderOptions", "threads", "an integer in [0, 4096], got " + std::to_string(threads));
  }
  tessellation.Check();
  if (tile_size < 4 || tile_size > 256 || tile_size % 4 != 0) {
    throw InputError("RenderOptions", "tile_size",
                     "a multiple of 4 in [4, 256], got " + std::to_string(tile_size));
  }
  if (build_quality < 0 || build_quality > 2) {
    throw InputError("RenderOptions", "build_quality",
                     "0 (low), 1 (medium) or 2 (high), got " + std::to_string(build_quality));
  }
  if (object_pixels_only && !geometry_only) {
    throw InputError("RenderOptions", "object_pixels_only",
                     "only with geometry_only (a shaded frame needs every pixel)");
  }
  if (!std::isfinite(shadow_bias) || shadow_bias < 0.0 || shadow_bias > 0.1) {
    throw InputError("RenderOptions", "shadow_bias",
                     "a distance in [0, 0.1] metres, got " + std::to_string(shadow_bias));
  }
}

Vec3 RenderedFrame::LinearAt(int x, int y) const {
  const size_t i = 3 * PixelIndex(x, y);
  return {linear_rgb[i], linear_rgb[i + 1], linear_rgb[i + 2]};
}

Box2 AloneResult::Bounds() const {
  Box2 b;
  if (hit_pixels == 0) return b;
  b.x_min = x_min;
  b.y_min = y_min;
  b.x_max = x_max;
  b.y_max = y_max;
  return b;
}

// ---------------------------------------------------------------------------
// Scene construction

RTCScene RenderScene::Impl::NewScene(RTCDevice device) const {
  RTCScene s = rtcNewScene(device);
  rtcSetSceneFlags(s, options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
  static constexpr RTCBuildQuality kQuality[3] = {RTC_BUILD_QUALITY_LOW, RTC_BUILD_QUALITY_MEDIUM,
                                                  RTC_BUILD_QUALITY_HIGH};
  rtcSetSceneBuildQuality(s, kQuality[options.build_quality]);
  return s;
}

// Float copies of the intrinsics and the camera pose (ray generation).
void RenderScene::Impl::InitCamera() {
  const Intrinsics& k = scene.intrinsics;
  width = k.width;
  height = k.height;
  fx = static_cast<float>(k.fx);
  fy = static_cast<float>(k.fy);
  cx = static_cast<float>(k.cx);
  cy = static_cast<float>(k.cy);
  const Rigid3 world_from_cam = scene.cam_from_world.Inverse();
  world_from_cam_r = world_from_cam.RotationMatrix().cast<float>();
  cam_from_world_r = scene.cam_from_world.RotationMatrix().cast<float>();
  cam_origin = world_from_cam.translation.cast<float>();
}

void RenderScene::Impl::Build() {
  RTCDevice device = EmbreeDevice();
  InitCamera();
  for (const Material& m : scene.materials) materials.emplace_back(m);
  // (Shading alone reads the environment: a geometry-only pass does not build it.)
  if (!options.geometry_only) environment = std::make_unique<EnvironmentSampler>(scene.environment);
  for (const Light& l : scene.lights) lights.push_back(MakeLightData(l));

  top = NewScene(device);
  const int num_objects = static_cast<int>(scene.objects.size());
  instances.resize(num_objects + 1);
  for (int i = 0; i <= num_objects; ++i) BuildInstance(device, i);
  rtcCommitScene(top);
}

// Instance i (object i, or the background for i == the number of objects):
// its parts in its own scene, instanced into `top` and, for an object, into
// its solo scene.
void RenderScene::Impl::BuildInstance(RTCDevice device, int i) {
  const int num_objects = static_cast<int>(scene.objects.size());
  InstanceData& inst = instances[i];
  const bool background = i == num_objects;
  const std::vector<Primitive>& parts = background ? scene.background : scene.objects[i].parts;
  const Rigid3 world_from_instance = background ? Rigid3() : scene.objects[i].world_from_object;
  inst.rotation = world_from_instance.RotationMatrix().cast<float>();
  inst.cam_rotation =
      (scene.cam_from_world.RotationMatrix() * world_from_instance.RotationMatrix()).cast<float>();
  inst.instance_id = background ? 0u : static_cast<std::uint32_t>(scene.objects[i].instance_id);
  inst.object_index = background ? -1 : i;
  inst.scene = NewScene(device);
  inst.geoms.resize(parts.size());
  for (size_t j = 0; j < parts.size(); ++j) AddGeometry(device, parts[j], j, inst);
  rtcCommitScene(inst.scene);
  SetCameraCorners(inst, world_from_instance);

  float xfm[12];
  const Eigen::Matrix3d r = world_from_instance.RotationMatrix();
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row) xfm[3 * c + row] = static_cast<float>(r(row, c));
  }
  for (int row = 0; row < 3; ++row) xfm[9 + row] = static_cast<float>(world_from_instance.translation[row]);
  auto attach = [&](RTCScene target) {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(g, inst.scene);
    rtcSetGeometryTimeStepCount(g, 1);
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, xfm);
    rtcCommitGeometry(g);
    // The instance's geometry id is its index in `instances`, in both scenes.
    rtcAttachGeometryByID(target, g, static_cast<unsigned>(i));
    rtcReleaseGeometry(g);
  };
  attach(top);
  if (!background) {
    inst.solo = NewScene(device);
    attach(inst.solo);
    rtcCommitScene(inst.solo);
  }
}

// InstanceData::cam_corners from the bounds Embree computed for inst.scene.
void RenderScene::Impl::SetCameraCorners(InstanceData& inst, const Rigid3& world_from_instance) const {
  RTCBounds b;
  rtcGetSceneBounds(inst.scene, &b);
  const double lo[3] = {b.lower_x, b.lower_y, b.lower_z}, hi[3] = {b.upper_x, b.upper_y, b.upper_z};
  bool finite = true, empty = false;
  for (int a = 0; a < 3; ++a) {
    finite = finite && std::isfinite(lo[a]) && std::isfinite(hi[a]);
    empty = empty || lo[a] > hi[a];
  }
  inst.bounds = !finite ? InstanceData::Bounds::kUnknown
                        : (empty ? InstanceData::Bounds::kEmpty : InstanceData::Bounds::kBox);
  const Rigid3 cam_from_instance = scene.cam_from_world * world_from_instance;
  for (int c = 0; c < 8; ++c) {
    inst.cam_corners[c] =
        cam_from_instance * Vec3(c & 1 ? hi[0] : lo[0], c & 2 ? hi[1] : lo[1], c & 4 ? hi[2] : lo[2]);
  }
}

// Part j of an instance: tessellated, attached to inst.scene with geometry id j.
void RenderScene::Impl::AddGeometry(RTCDevice device, const Primitive& prim, size_t j, InstanceData& inst) {
  TessellatedMesh mesh = Tessellate(prim, options.tessellation);
  geometry_stats.triangles += static_cast<long long>(mesh.triangles.size());
  geometry_stats.max_deviation = std::max(geometry_stats.max_deviation, mesh.max_deviation);
  GeomData& g = inst.geoms[j];
  const size_t nv = mesh.positions.size();
  FillGeomData(prim, mesh, g);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, g.vertices.data(), 0,
                             3 * sizeof(float), nv);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, g.indices.data(), 0,
                             3 * sizeof(std::uint32_t), mesh.triangles.size());
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(inst.scene, geom, static_cast<unsigned>(j));
  rtcReleaseGeometry(geom);
}

RenderScene::RenderScene(const SceneInstance& scene, const RenderOptions& options) : impl_(new Impl) {
  options.Check();
  ValidateSceneInstance(scene);
  impl_->scene = scene;
  impl_->options = options;
  impl_->Build();
}

RenderScene::~RenderScene() = default;
RenderScene::RenderScene(RenderScene&&) noexcept = default;
RenderScene& RenderScene::operator=(RenderScene&&) noexcept = default;

const SceneInstance& RenderScene::scene() const { return impl_->scene; }
const RenderOptions& RenderScene::options() const { return impl_->options; }
SceneGeometryStats RenderScene::GeometryStats() const { return impl_->geometry_stats; }
RTCScene RenderScene::EmbreeTopLevelScene() const { return impl_->top; }

void RenderScene::CameraRay(double x, double y, Vec3* origin_world, Vec3* direction_world) const {
  const Rigid3 world_from_cam = impl_->scene.cam_from_world.Inverse();
  const Intrinsics& k = impl_->scene.intrinsics;
  *origin_world = world_from_cam.translation;
  *direction_world = world_from_cam.rotation * Vec3((x - k.cx) / k.fx, (y - k.cy) / k.fy, 1.0);
}

// ---------------------------------------------------------------------------
// Tracing

void RenderScene::Impl::Intersect(RTCScene s, const int* valid, RTCRayHit16& rh, bool coherent) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  if (options.packets) {
    rtcIntersect16(valid, s, &ctx, &rh);
    return;
  }
  for (int l = 0; l < kLanes; ++l) {
    if (!valid[l]) continue;
    RTCRayHit one;
    InitRayHit1(one, V3f(rh.ray.org_x[l], rh.ray.org_y[l], rh.ray.org_z[l]),
                V3f(rh.ray.dir_x[l], rh.ray.dir_y[l], rh.ray.dir_z[l]), rh.ray.tfar[l]);
    one.ray.tnear = rh.ray.tnear[l];
    rtcIntersect1(s, &ctx, &one);
    rh.ray.tfar[l] = one.ray.tfar;
    rh.hit.u[l] = one.hit.u;
    rh.hit.v[l] = one.hit.v;
    rh.hit.Ng_x[l] = one.hit.Ng_x;
    rh.hit.Ng_y[l] = one.hit.Ng_y;
    rh.hit.Ng_z[l] = one.hit.Ng_z;
    rh.hit.primID[l] = one.hit.primID;
    rh.hit.geomID[l] = one.hit.geomID;
    rh.hit.instID[0][l] = one.hit.instID[0];
  }
}

void RenderScene::Impl::Occluded(RTCScene s, const int* valid, RTCRay16& r) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  // (RTC_INTERSECT_CONTEXT_FLAG_COHERENT here made rtcOccluded16 never return
  // on the demo scene with Embree 3.13.5; the default, incoherent, is used.)
  if (options.packets) {
    rtcOccluded16(valid, s, &ctx, &r);
    return;
  }
  for (int l = 0; l < kLanes; ++l) {
    if (!valid[l]) continue;
    RTCRay one;
    one.org_x = r.org_x[l];
    one.org_y = r.org_y[l];
    one.org_z = r.org_z[l];
    one.dir_x = r.dir_x[l];
    one.dir_y = r.dir_y[l];
    one.dir_z = r.dir_z[l];
    one.tnear = r.tnear[l];
    one.tfar = r.tfar[l];
    one.time = 0.0f;
    one.mask = 0xFFFFFFFFu;
    one.id = static_cast<unsigned>(l);
    one.flags = 0;
    rtcOccluded1(s, &ctx, &one);
    r.tfar[l] = one.tfar;
  }
}

V3f RenderScene::Impl::ShadingNormal(unsigned inst_id, unsigned geom_id, unsigned prim_id, float u, float v,
                                     const V3f& dir) const {
  const InstanceData& inst = instances[inst_id];
  const GeomData& g = inst.geoms[geom_id];
  const std::uint32_t* idx = g.tris[prim_id].v;
  const V3f ng = Rotate(inst.rotation, g.tris[prim_id].normal);
  V3f ns = ng;
  if (!g.normals.empty()) {
    const float w = 1.0f - u - v;
    const V3f n = Normalized(w * g.normals[idx[0]] + u * g.normals[idx[1]] + v * g.normals[idx[2]]);
    if (n.allFinite()) ns = Rotate(inst.rotation, n);
  }
  return ng.dot(dir) > 0.0f ? V3f(-ns) : ns;
}

// ---------------------------------------------------------------------------
// Shading (docs/rendering.md, "Materials", "Lights")

// Fills the shading state of the lanes that hit a surface; misses add the
// environment seen directly.
void RenderScene::Impl::Gather(const int* valid, const RTCRayHit16& rh, ShadeState& st, Accum& acc) const {
  st.any_specular = false;
  st.hits = 0;
  for (int l = 0; l < kLanes; ++l) {
    const bool hit = valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
    st.hit[l] = hit ? 1.0f : 0.0f;
    if (!hit) {
      ClearLane(l, st);
      if (valid[l] && scene.environment.visible) {
        const V3f e =
            environment->Radiance(Normalized(V3f(rh.ray.dir_x[l], rh.ray.dir_y[l], rh.ray.dir_z[l])));
        acc.r[l] += e.x();
        acc.g[l] += e.y();
        acc.b[l] += e.z();
      }
      continue;
    }
    ++st.hits;
    GatherHit(l, rh, st);
  }
  OrientLanes(rh, st);
}

// Lane l's hit: point, geometric and interpolated shading normal, albedo
// (textured or not) and material.
void RenderScene::Impl::GatherHit(int l, const RTCRayHit16& rh, ShadeState& st) const {
  const InstanceData& inst = instances[rh.hit.instID[0][l]];
  const GeomData& g = inst.geoms[rh.hit.geomID[l]];
  const unsigned prim = rh.hit.primID[l];
  const GeomData::Tri& tri = g.tris[prim];
  const std::uint32_t* idx = tri.v;
  const float u = rh.hit.u[l], v = rh.hit.v[l], w = 1.0f - u - v;
  const float t = rh.ray.tfar[l];
  st.px[l] = rh.ray.org_x[l] + t * rh.ray.dir_x[l];
  st.py[l] = rh.ray.org_y[l] + t * rh.ray.dir_y[l];
  st.pz[l] = rh.ray.org_z[l] + t * rh.ray.dir_z[l];
  const V3f ng = Rotate(inst.rotation, tri.normal);
  st.ngx[l] = ng.x();
  st.ngy[l] = ng.y();
  st.ngz[l] = ng.z();
  // Interpolated, not yet normalised (the vector loop does that).
  const V3f ns =
      g.normals.empty()
          ? ng
          : Rotate(inst.rotation, w * g.normals[idx[0]] + u * g.normals[idx[1]] + v * g.normals[idx[2]]);
  st.nsx[l] = ns.x();
  st.nsy[l] = ns.y();
  st.nsz[l] = ns.z();
  const MaterialSampler& m = materials[g.material];
  V3f albedo = m.albedo();
  if (m.textured()) {
    const V3f local = w * g.local[idx[0]] + u * g.local[idx[1]] + v * g.local[idx[2]];
    if (!g.uvs.empty()) {
      const Eigen::Vector2f uv = w * g.uvs[idx[0]] + u * g.uvs[idx[1]] + v * g.uvs[idx[2]];
      albedo = m.Albedo(local, tri.part, g.bounds, &uv);
    } else {
      albedo = m.Albedo(local, tri.part, g.bounds, nullptr);
    }
  }
  st.ar[l] = albedo.x();
  st.ag[l] = albedo.y();
  st.ab[l] = albedo.z();
  st.ks[l] = m.specular();
  st.shin[l] = m.shininess();
  st.cut[l] = m.specular_cutoff();
  st.any_specular = st.any_specular || m.specular() > 0.0f;
}

// One sample of `light` for every shaded lane (u1, u2 filled by the caller for
// soft lights): direction, shadow-ray length, irradiance times cos(theta_i).
void RenderScene::Impl::SampleLight(const LightData& light, const ShadeState& st, LightSample& ls) const {
  const float bias = static_cast<float>(options.shadow_bias);
  // One loop per light type, so that each vectorises.
  alignas(64) float scale[kLanes];
  alignas(64) int ok[kLanes];
  switch (light.type) {
    case Light::Type::kDirectional:
      SampleDirectional(light, ls, scale, ok);
      break;
    case Light::Type::kPoint:
      SamplePoint(light, st, bias, ls, scale, ok);
      break;
    case Light::Type::kArea:
      SampleArea(light, st, bias, ls, scale, ok);
      break;
  }
  for (int l = 0; l < kLanes; ++l) {
    const float cos_i = st.nsx[l] * ls.wx[l] + st.nsy[l] * ls.wy[l] + st.nsz[l] * ls.wz[l];
    const float cos_g = st.ngx[l] * ls.wx[l] + st.ngy[l] * ls.wy[l] + st.ngz[l] * ls.wz[l];
    const bool on = (ok[l] != 0) & (st.hit[l] > 0.0f) & (cos_i > 0.0f) & (cos_g > 0.0f);
    const float e = on ? cos_i * scale[l] : 0.0f;
    ls.active[l] = on ? -1 : 0;
    ls.tfar[l] = std::max(0.0f, ls.tfar[l]);
    ls.er[l] = e * light.radiance.x();
    ls.eg[l] = e * light.radiance.y();
    ls.eb[l] = e * light.radiance.z();
  }
}

// One cosine-distributed environment direction per shaded lane (u1, u2 from
// the caller); the estimator pi f L makes e = pi L.
void RenderScene::Impl::SampleEnvironment(const ShadeState& st, LightSample& ls) const {
  for (int l = 0; l < kLanes; ++l) {
    const float nx = st.nsx[l], ny = st.nsy[l], nz = st.nsz[l];
    const float sign = std::copysign(1.0f, nz);
    const float a = -1.0f / (sign + nz);
    const float c = nx * ny * a;
    const float tx = 1.0f + sign * nx * nx * a, ty = sign * c, tz = -sign * nx;
    const float bx = c, by = sign + ny * ny * a, bz = -ny;
    const float r = std::sqrt(ls.u1[l]);
    float sp, cp;
    SinCos2Pi(ls.u2[l], &sp, &cp);
    const float z = std::sqrt(std::max(0.0f, 1.0f - ls.u1[l]));
    const float wx = tx * (r * cp) + bx * (r * sp) + nx * z;
    const float wy = ty * (r * cp) + by * (r * sp) + ny * z;
    const float wz = tz * (r * cp) + bz * (r * sp) + nz * z;
    const bool ok = (st.hit[l] > 0.0f) & ((st.ngx[l] * wx + st.ngy[l] * wy + st.ngz[l] * wz) > 0.0f);
    ls.active[l] = ok ? -1 : 0;
    ls.wx[l] = wx;
    ls.wy[l] = wy;
    ls.wz[l] = wz;
    ls.tfar[l] = kInf;
    const float e = ok ? kPiF : 0.0f;
    ls.er[l] = ls.eg[l] = ls.eb[l] = e;
  }
  const V3f& color = environment->environment().color.cast<float>();
  for (int l = 0; l < kLanes; ++l) {
    if (environment->uniform()) {
      ls.er[l] *= color.x();
      ls.eg[l] *= color.y();
      ls.eb[l] *= color.z();
    } else if (ls.active[l]) {
      const V3f e = environment->Radiance(V3f(ls.wx[l], ls.wy[l], ls.wz[l]));
      ls.er[l] *= e.x();
      ls.eg[l] *= e.y();
      ls.eb[l] *= e.z();
    }
  }
}

// Multiplies the sample's irradiance by the BRDF, traces its shadow rays (if
// shadows are on) and adds the unoccluded contributions, times `weight`.
void RenderScene::Impl::AddContribution(const ShadeState& st, float weight, LightSample& ls, Accum& acc,
                                        RenderStats& stats) const {
  int active = 0;
  for (int l = 0; l < kLanes; ++l) {
    // Lambert part: (1 - ks) albedo / pi.
    const float f = weight * st.kd[l] * kInvPiF;
    ls.cr[l] = f * st.ar[l] * ls.er[l];
    ls.cg[l] = f * st.ag[l] * ls.eg[l];
    ls.cb[l] = f * st.ab[l] * ls.eb[l];
    active += ls.active[l] ? 1 : 0;
  }
  if (active == 0) return;
  if (st.any_specular) {
    // Blinn-Phong lobe, energy-normalised: ks (s + 8) / (8 pi) (n.h)^s.
    // n.h for every lane first (a vector loop: the same IEEE operations per
    // lane as Normalized() and the dot product), then the scalar pow only for
    // the lanes whose lobe is not negligible.
    alignas(64) float nh_l[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const float hx = ls.wx[l] + st.wox[l], hy = ls.wy[l] + st.woy[l], hz = ls.wz[l] + st.woz[l];
      const float inv = 1.0f / std::sqrt(hx * hx + (hy * hy + hz * hz));  // Eigen squaredNorm order
      nh_l[l] = st.nsx[l] * (hx * inv) + st.nsy[l] * (hy * inv) + st.nsz[l] * (hz * inv);
    }
    for (int l = 0; l < kLanes; ++l) {
      if (!ls.active[l] || !(st.ks[l] > 0.0f)) continue;
      const float nh = nh_l[l];
      if (!(nh > st.cut[l])) continue;
      const float lobe = weight * st.ks[l] * (st.shin[l] + 8.0f) / (8.0f * kPiF) * std::pow(nh, st.shin[l]);
      ls.cr[l] += lobe * ls.er[l];
      ls.cg[l] += lobe * ls.eg[l];
      ls.cb[l] += lobe * ls.eb[l];
    }
  }
  if (!scene.settings.shadows) {
    for (int l = 0; l < kLanes; ++l) {
      const float m = ls.active[l] ? 1.0f : 0.0f;
      acc.r[l] += m * ls.cr[l];
      acc.g[l] += m * ls.cg[l];
      acc.b[l] += m * ls.cb[l];
    }
    return;
  }
  const float bias = static_cast<float>(options.shadow_bias);
  alignas(64) RTCRay16 r;
  for (int l = 0; l < kLanes; ++l) {
    r.org_x[l] = st.px[l] + bias * st.ngx[l];
    r.org_y[l] = st.py[l] + bias * st.ngy[l];
    r.org_z[l] = st.pz[l] + bias * st.ngz[l];
    r.dir_x[l] = ls.wx[l];
    r.dir_y[l] = ls.wy[l];
    r.dir_z[l] = ls.wz[l];
    r.tnear[l] = 0.0f;
    r.tfar[l] = ls.tfar[l];
    r.time[l] = 0.0f;
    r.mask[l] = 0xFFFFFFFFu;
    r.id[l] = static_cast<unsigned>(l);
    r.flags[l] = 0;
  }
  stats.shadow_rays += active;
  Occluded(top, ls.active, r);
  for (int l = 0; l < kLanes; ++l) {
    // Occluded rays come back with tfar = -inf.
    const float m = ((ls.active[l] != 0) & (r.tfar[l] >= 0.0f)) ? 1.0f : 0.0f;
    acc.r[l] += m * ls.cr[l];
    acc.g[l] += m * ls.cg[l];
    acc.b[l] += m * ls.cb[l];
  }
}

// Shades one packet of camera samples: adds each lane's radiance to acc.
// Random numbers are drawn per lane from the lane's own Rng in a fixed order
// (light by light, sample by sample, then the environment), so a pixel's value
// does not depend on its neighbours or on the schedule.
void RenderScene::Impl::ShadeSample(const int* valid, const RTCRayHit16& rh, LaneRngs& rngs, Accum& acc,
                                    RenderStats& stats) const {
  const RenderSettings& set = scene.settings;
  ShadeState st;
  Gather(valid, rh, st, acc);
  if (st.hits == 0) return;
  const int k = set.light_samples;
  const float inv_k = 1.0f / static_cast<float>(k);
  LightSample ls;
  for (const LightData& light : lights) {
    const int samples = light.soft ? k : 1;
    for (int j = 0; j < samples; ++j) {
      for (int l = 0; l < kLanes; ++l) {
        ls.u1[l] = ls.u2[l] = 0.0f;
        if (light.soft && st.hit[l] > 0.0f) {
          UniformPair(rngs[l], &ls.u1[l], &ls.u2[l]);
        }
      }
      SampleLight(light, st, ls);
      AddContribution(st, light.soft ? inv_k : 1.0f, ls, acc, stats);
    }
  }
  if (set.ambient_occlusion && set.shadows) {
    for (int j = 0; j < k; ++j) {
      for (int l = 0; l < kLanes; ++l) {
        ls.u1[l] = ls.u2[l] = 0.0f;
        if (st.hit[l] > 0.0f) {
          UniformPair(rngs[l], &ls.u1[l], &ls.u2[l]);
        }
      }
      SampleEnvironment(st, ls);
      AddContribution(st, inv_k, ls, acc, stats);
    }
  } else {
    // Unshadowed environment: diffuse irradiance from the SH projection
    // (Ramamoorthi and Hanrahan 2001: E = sum A_l L_lm Y_lm(n), clamped >= 0).
    const auto& sh = environment->sh();
    constexpr float a0 = kPiF * 0.282095f, a1 = 2.0f * kPiF / 3.0f * 0.488603f, a2 = kPiF / 4.0f;
    float c[3][9];
    for (int ch = 0; ch < 3; ++ch) {
      c[ch][0] = a0 * sh[0][ch];
      for (int i = 1; i < 4; ++i) c[ch][i] = a1 * sh[i][ch];
      c[ch][4] = a2 * 1.092548f * sh[4][ch];
      c[ch][5] = a2 * 1.092548f * sh[5][ch];
      c[ch][6] = a2 * 0.315392f * sh[6][ch];
      c[ch][7] = a2 * 1.092548f * sh[7][ch];
      c[ch][8] = a2 * 0.546274f * sh[8][ch];
    }
    for (int l = 0; l < kLanes; ++l) {
      const float x = st.nsx[l], y = st.nsy[l], z = st.nsz[l];
      const float b1 = y, b2 = z, b3 = x, b4 = x * y, b5 = y * z, b6 = 3 * z * z - 1, b7 = x * z,
                  b8 = x * x - y * y;
      float er = c[0][0] + c[0][1] * b1 + c[0][2] * b2 + c[0][3] * b3 + c[0][4] * b4 + c[0][5] * b5 +
                 c[0][6] * b6 + c[0][7] * b7 + c[0][8] * b8;
      float eg = c[1][0] + c[1][1] * b1 + c[1][2] * b2 + c[1][3] * b3 + c[1][4] * b4 + c[1][5] * b5 +
                 c[1][6] * b6 + c[1][7] * b7 + c[1][8] * b8;
      float eb = c[2][0] + c[2][1] * b1 + c[2][2] * b2 + c[2][3] * b3 + c[2][4] * b4 + c[2][5] * b5 +
                 c[2][6] * b6 + c[2][7] * b7 + c[2][8] * b8;
      const float f = st.hit[l] * st.kd[l] * kInvPiF;
      acc.r[l] += f * st.ar[l] * (er > 0.0f ? er : 0.0f);
      acc.g[l] += f * st.ag[l] * (eg > 0.0f ? eg : 0.0f);
      acc.b[l] += f * st.ab[l] * (eb > 0.0f ? eb : 0.0f);
    }
  }
}

// 2^bits multi-jittered patterns of samples_per_pixel points (4096 up to 32
// spp, fewer above so the table stays at 1 MB), from one Rng seeded by
// SeedFor(seed, "pixel_patterns", {frame_index, spp}). Each pixel picks one with
// its own Rng: every pixel's samples are a multi-jittered set, at the cost of
// one draw instead of a fresh shuffle.
RenderScene::Impl::PatternTable RenderScene::Impl::MakePatterns() const {
  const int spp = scene.settings.samples_per_pixel;
  PatternTable t;
  t.bits = 12;
  while (t.bits > 6 && (spp << t.bits) > (1 << 17)) --t.bits;
  const int count = 1 << t.bits;
  t.xy.resize(static_cast<size_t>(count) * 2 * spp);
  Rng rng(SeedFor(scene.seed, "pixel_patterns",
                  {static_cast<std::uint64_t>(scene.frame_index), static_cast<std::uint64_t>(spp)}));
  const std::pair<int, int> grid = StratificationGrid(spp);
  for (int p = 0; p < count; ++p)
    MultiJitteredSamples(spp, grid, rng, &t.xy[static_cast<size_t>(p) * 2 * spp]);
  return t;
}

// The unit normal (camera frame, facing the camera) of lane l's hit, the ray
// through image point (sx, sy).
V3f RenderScene::Impl::CameraNormal(const InstanceData& inst, const RTCRayHit16& rh, int l, float sx,
                                    float sy) const {
  // In the camera frame directly: the ray direction there is (x', y', 1).
  const float inv_fx = 1.0f / fx, inv_fy = 1.0f / fy;
  const GeomData& g = inst.geoms[rh.hit.geomID[l]];
  const unsigned prim = rh.hit.primID[l];
  const std::uint32_t* idx = g.tris[prim].v;
  const float u = rh.hit.u[l], v = rh.hit.v[l], w = 1.0f - u - v;
  const V3f ng = Rotate(inst.cam_rotation, g.tris[prim].normal);
  V3f n = g.normals.empty() ? ng
                            : Rotate(inst.cam_rotation,
                                     w * g.normals[idx[0]] + u * g.normals[idx[1]] + v * g.normals[idx[2]]);
  const float n2 = n.squaredNorm();
  n = n2 > 1e-30f ? V3f(n * (1.0f / std::sqrt(n2))) : ng;
  // Only the sign matters here: reciprocal focal lengths are fine.
  const float facing = ng.x() * (sx - cx) * inv_fx + ng.y() * (sy - cy) * inv_fy + ng.z();
  if (facing > 0.0f) n = -n;
  return n;
}

// Pixel-centre rays of one block: depth, instance ids, visible-pixel counts
// (tile_counts) and, when written, normals.
void RenderScene::Impl::TraceBlockCentres(const PixelBlock& b, RenderedFrame& frame, long long* tile_counts,
                                          RenderStats& stats) const {
  const bool normals = scene.settings.write_normals;
  alignas(64) RTCRayHit16 rh;
  alignas(64) float sx[kLanes], sy[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    sx[l] = static_cast<float>(b.px[l]);
    sy[l] = static_cast<float>(b.py[l]);
    stats.pixel_centre_rays += b.valid[l] ? 1 : 0;
  }
  FillCameraRays(sx, sy, rh);
  Intersect(top, b.valid, rh, true);
  for (int l = 0; l < kLanes; ++l) {
    if (!b.valid[l]) continue;
    const size_t pi = frame.PixelIndex(b.px[l], b.py[l]);
    if (rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) {
      frame.depth[pi] = kInf;
      frame.instance_id[pi] = 0;
      continue;
    }
    const InstanceData& inst = instances[rh.hit.instID[0][l]];
    frame.depth[pi] = rh.ray.tfar[l];
    frame.instance_id[pi] = inst.instance_id;
    if (inst.object_index >= 0) ++tile_counts[inst.object_index];
    if (normals) {
      const V3f n = CameraNormal(inst, rh, l, sx[l], sy[l]);
      for (int c = 0; c < 3; ++c) frame.normals[3 * pi + c] = n[c];
    }
  }
}

// The camera samples of one block, shaded and averaged into `linear` (3
// floats per pixel). `pattern` (2 spp kLanes floats) and `rngs` are scratch.
void RenderScene::Impl::ShadeBlock(const PixelBlock& b, const PatternTable& patterns,
                                   std::uint64_t frame_seed, float* pattern, LaneRngs& rngs, float* linear,
                                   const RenderedFrame& frame, RenderStats& stats) const {
  const int spp = scene.settings.samples_per_pixel;
  // Camera samples: each pixel's own Rng picks one multi-jittered pattern.
  // Stored sample-major: pattern[(2 s) * 16 + l] = x, pattern[(2 s + 1) * 16 + l] = y.
  for (int l = 0; l < kLanes; ++l) {
    rngs[l] = Rng(b.valid[l] ? PixelSeed(frame_seed, b.px[l], b.py[l]) : 0);
    const float* one =
        b.valid[l] ? &patterns.xy[static_cast<size_t>(rngs[l].NextU32() >> (32 - patterns.bits)) * 2 * spp]
                   : patterns.xy.data();
    for (int s = 0; s < spp; ++s) {
      pattern[static_cast<size_t>(2 * s) * kLanes + l] = one[2 * s];
      pattern[static_cast<size_t>(2 * s + 1) * kLanes + l] = one[2 * s + 1];
    }
  }
  alignas(64) RTCRayHit16 rh;
  alignas(64) float sx[kLanes], sy[kLanes];
  Accum acc;
  for (int l = 0; l < kLanes; ++l) acc.r[l] = acc.g[l] = acc.b[l] = 0.0f;
  for (int s = 0; s < spp; ++s) {
    const float* jx = &pattern[static_cast<size_t>(s) * 2 * kLanes];
    const float* jy = jx + kLanes;
    for (int l = 0; l < kLanes; ++l) {
      sx[l] = (static_cast<float>(b.px[l]) - 0.5f) + jx[l];
      sy[l] = (static_cast<float>(b.py[l]) - 0.5f) + jy[l];
      stats.camera_rays += b.valid[l] ? 1 : 0;
    }
    FillCameraRays(sx, sy, rh);
    Intersect(top, b.valid, rh, true);
    ShadeSample(b.valid, rh, rngs, acc, stats);
  }
  const float inv_spp = 1.0f / static_cast<float>(spp);
  for (int l = 0; l < kLanes; ++l) {
    if (!b.valid[l]) continue;
    const size_t pi = frame.PixelIndex(b.px[l], b.py[l]);
    linear[3 * pi] = acc.r[l] * inv_spp;
    linear[3 * pi + 1] = acc.g[l] * inv_spp;
    linear[3 * pi + 2] = acc.b[l] * inv_spp;
  }
}

bool RenderScene::Impl::MayShow(const InstanceData& inst, int x0, int x1, int y0, int y1) const {
  if (inst.bounds == InstanceData::Bounds::kEmpty) return false;
  if (inst.bounds == InstanceData::Bounds::kUnknown) return true;
  // The rays through pixel coordinates (u, v) have camera-frame directions
  // (a, b, 1) with a = (u - cx) / fx, b = (v - cy) / fy and t >= 0: the cone
  // a0 z <= x <= a1 z, b0 z <= y <= b1 z, z >= 0. A box (convex) entirely on
  // the outer side of one of those planes misses every such ray. Slack: one
  // pixel, plus a relative margin for the float directions of far pixels.
  const Intrinsics& k = scene.intrinsics;
  auto slack = [](double d) { return 1.0 + 1e-5 * std::abs(d); };
  const double a0 = (x0 - k.cx - slack(x0 - k.cx)) / k.fx, a1 = (x1 - k.cx + slack(x1 - k.cx)) / k.fx;
  const double b0 = (y0 - k.cy - slack(y0 - k.cy)) / k.fy, b1 = (y1 - k.cy + slack(y1 - k.cy)) / k.fy;
  // Each plane in turn, leaving at the first corner on its inner side.
  auto outside = [&](auto&& beyond) {
    for (const Vec3& p : inst.cam_corners) {
      if (!beyond(p)) return false;
    }
    return true;
  };
  return !(outside([&](const Vec3& p) { return p.x() < a0 * p.z(); }) ||
           outside([&](const Vec3& p) { return p.x() > a1 * p.z(); }) ||
           outside([&](const Vec3& p) { return p.y() < b0 * p.z(); }) ||
           outside([&](const Vec3& p) { return p.y() > b1 * p.z(); }) ||
           outside([&](const Vec3& p) { return p.z() < 0.0; }));
}

void RenderScene::Impl::RenderTile(long long tile, const PatternTable& patterns,
                                   const std::vector<int>* shown, float* linear, RenderedFrame& frame,
                                   long long* counts, RenderStats& tile_stats) const {
  const int ts = options.tile_size;
  const int tiles_x = (width + ts - 1) / ts;
  const int tx0 = static_cast<int>(tile % tiles_x) * ts;
  const int ty0 = static_cast<int>(tile / tiles_x) * ts;
  const int tx1 = std::min(width, tx0 + ts);
  const int ty1 = std::min(height, ty0 + ts);
  const int spp = scene.settings.samples_per_pixel;
  const std::uint64_t frame_seed =
      SeedFor(scene.seed, "pixel", {static_cast<std::uint64_t>(scene.frame_index)});
  // (Not needed by a geometry-only pass: no allocation there.)
  std::vector<float> pattern(options.geometry_only ? 0 : static_cast<size_t>(kLanes) * 2 * spp);
  LaneRngs rngs = UnseededLaneRngs(std::make_index_sequence<kLanes>());
  RenderStats stats;  // local: no shared cache line while the tile runs
  // Visible-pixel counters, local for the same reason (neighbouring tiles'
  // counters share cache lines), copied out at the end.
  const size_t num_objects = instances.size() - 1;
  long long local_counts[64];
  long long* const tile_counts = num_objects <= 64 ? local_counts : counts;
  std::fill_n(tile_counts, num_objects, 0LL);

  for (int by = ty0; by < ty1; by += 4) {
    for (int bx = tx0; bx < tx1; bx += 4) {
      if (shown != nullptr && std::none_of(shown->begin(), shown->end(), [&](int i) {
            return MayShow(instances[i], bx, bx + 3, by, by + 3);
          }))
        continue;
      PixelBlock b;
      for (int l = 0; l < kLanes; ++l) {
        b.px[l] = bx + (l & 3);
        b.py[l] = by + (l >> 2);
        b.valid[l] = (b.px[l] < tx1 && b.py[l] < ty1) ? -1 : 0;
      }
      TraceBlockCentres(b, frame, tile_counts, stats);
      if (options.geometry_only) continue;
      ShadeBlock(b, patterns, frame_seed, pattern.data(), rngs, linear, frame, stats);
    }
  }
  tile_stats = stats;
  if (tile_counts != counts) std::copy_n(tile_counts, num_objects, counts);
}

// Linear radiance -> blur -> exposure -> sRGB -> noise -> 8 bit.
void RenderScene::Impl::Finish(const float* linear, RenderedFrame& frame) const {
  const RenderSettings& set = scene.settings;
  const int threads = options.threads;
  const size_t size = 3 * static_cast<size_t>(width) * height;
  const float* src = linear;
  // Uninitialised buffers: every element is written (by the threads that first touch them).
  std::unique_ptr<float[]> blurred;
  if (set.blur_sigma > 0.0) {
    const double sigma = set.blur_sigma;
    const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
    std::vector<float> w(2 * radius + 1);
    double sum = 0.0;
    for (int i = -radius; i <= radius; ++i) sum += std::exp(-0.5 * i * i / (sigma * sigma));
    for (int i = -radius; i <= radius; ++i) {
      w[i + radius] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)) / sum);
    }
    std::unique_ptr<float[]> tmp(new float[size]);
    blurred.reset(new float[size]);
    ParallelFor(height, threads, [&](long long y) {
      for (int x = 0; x < width; ++x) {
        float a[3] = {0, 0, 0};
        for (int i = -radius; i <= radius; ++i) {
          const int xx = std::clamp(x + i, 0, width - 1);
          const float* p = &linear[3 * (static_cast<size_t>(y) * width + xx)];
          for (int c = 0; c < 3; ++c) a[c] += w[i + radius] * p[c];
        }
        for (int c = 0; c < 3; ++c) tmp[3 * (static_cast<size_t>(y) * width + x) + c] = a[c];
      }
    });
    ParallelFor(height, threads, [&](long long y) {
      for (int x = 0; x < width; ++x) {
        float a[3] = {0, 0, 0};
        for (int i = -radius; i <= radius; ++i) {
          const int yy = std::clamp(static_cast<int>(y) + i, 0, height - 1);
          const float* p = &tmp[3 * (static_cast<size_t>(yy) * width + x)];
          for (int c = 0; c < 3; ++c) a[c] += w[i + radius] * p[c];
        }
        for (int c = 0; c < 3; ++c) blurred[3 * (static_cast<size_t>(y) * width + x) + c] = a[c];
      }
    });
    src = blurred.get();
  }
  const float exposure = static_cast<float>(set.exposure);
  const double sigma = set.noise_sigma;
  const SrgbEncoder& srgb = SharedSrgbEncoder();
  const std::uint64_t noise_seed =
      SeedFor(scene.seed, "sensor_noise", {static_cast<std::uint64_t>(scene.frame_index)});
  ParallelFor(height, threads, [&](long long y) {
    for (int x = 0; x < width; ++x) {
      const size_t pi = static_cast<size_t>(y) * width + x;
      if (sigma > 0.0) {
        Rng rng(PixelSeed(noise_seed, x, static_cast<int>(y)));
        for (int c = 0; c < 3; ++c) {
          const float v = exposure * src[3 * pi + c];
          const double s = (v > 0.0f ? LinearToSrgb(v) : 0.0) + sigma * rng.Normal();
          frame.rgb[3 * pi + c] =
              static_cast<std::uint8_t>(std::floor(std::clamp(s, 0.0, 1.0) * 255.0 + 0.5));
        }
      } else {
        for (int c = 0; c < 3; ++c) frame.rgb[3 * pi + c] = srgb.Encode(exposure * src[3 * pi + c]);
      }
    }
  });
}

RenderedFrame RenderScene::Render() const {
  const Impl& s = *impl_;
  RenderedFrame frame;
  frame.width = s.width;
  frame.height = s.height;
  const size_t n = static_cast<size_t>(s.width) * s.height;
  // The output vectors are allocated and filled concurrently (each task owns
  // one vector): their first-touch page faults dominate a geometry-only pass.
  ParallelFor(4, s.options.threads, [&](long long task) {
    switch (task) {
      case 0:
        frame.depth.assign(n, kInf);
        break;
      case 1:
        frame.instance_id.assign(n, 0);
        break;
      case 2:
        if (!s.options.geometry_only) frame.rgb.assign(3 * n, 0);
        break;
      default:
        if (s.scene.settings.write_normals) frame.normals.assign(3 * n, 0.0f);
        break;
    }
  });
  // Uninitialised: the tiles write every pixel (and first-touch their pages in parallel).
  std::unique_ptr<float[]> linear(s.options.geometry_only ? nullptr : new float[3 * n]);

  const int ts = s.options.tile_size;
  const long long tiles = static_cast<long long>((s.width + ts - 1) / ts) * ((s.height + ts - 1) / ts);
  const size_t num_objects = s.scene.objects.size();
  // One flat array (tile t's counters at t * num_objects): one allocation, not one per tile.
  std::vector<long long> tile_counts(static_cast<size_t>(tiles) * num_objects, 0);
  std::vector<RenderStats> tile_stats(tiles);
  const Impl::PatternTable patterns = s.options.geometry_only ? Impl::PatternTable() : s.MakePatterns();
  // object_pixels_only: the objects that may show anywhere in the image.
  std::vector<int> shown;
  for (size_t i = 0; s.options.object_pixels_only && i < num_objects; ++i) {
    if (s.MayShow(s.instances[i], 0, s.width - 1, 0, s.height - 1)) shown.push_back(static_cast<int>(i));
  }
  const std::vector<int>* only = s.options.object_pixels_only ? &shown : nullptr;
  ParallelFor(tiles, s.options.threads, [&](long long t) {
    s.RenderTile(t, patterns, only, linear.get(), frame, tile_counts.data() + t * num_objects, tile_stats[t]);
  });
  frame.visible_pixels.assign(num_objects, 0);
  for (long long t = 0; t < tiles; ++t) {
    for (size_t o = 0; o < num_objects; ++o) frame.visible_pixels[o] += tile_counts[t * num_objects + o];
    frame.stats.pixel_centre_rays += tile_stats[t].pixel_centre_rays;
    frame.stats.camera_rays += tile_stats[t].camera_rays;
    frame.stats.shadow_rays += tile_stats[t].shadow_rays;
  }
  if (!s.options.geometry_only) {
    s.Finish(linear.get(), frame);
    if (s.options.write_linear) frame.linear_rgb.assign(linear.get(), linear.get() + 3 * n);
  }
  return frame;
}

// ---------------------------------------------------------------------------
// Ground-truth queries

HitResult RenderScene::Impl::Hit1(RTCScene s, const Vec3& origin, const Vec3& direction, double t_max) const {
  HitResult result;
  const double len = direction.norm();
  if (!origin.allFinite() || !direction.allFinite() || !(len > 0.0) || std::isnan(t_max)) {
    throw InputError("FirstHit", "origin/direction/t_max",
                     "a finite origin, a finite non-zero direction and a t_max that is not NaN");
  }
  const V3f org = origin.cast<float>();
  const V3f dir = (direction / len).cast<float>();
  RTCRayHit rh;
  InitRayHit1(rh, org, dir, static_cast<float>(std::min<double>(t_max, std::numeric_limits<float>::max())));
  if (t_max <= 0.0) return result;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  rtcIntersect1(s, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return result;
  const InstanceData& inst = instances[rh.hit.instID[0]];
  result.hit = true;
  result.instance_id = static_cast<int>(inst.instance_id);
  result.object_index = inst.object_index;
  result.primitive_index = static_cast<int>(rh.hit.geomID);
  result.t = rh.ray.tfar;
  result.point = origin + result.t * (direction / len);
  result.normal = ShadingNormal(rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v, dir)
                      .cast<double>()
                      .normalized();
  return result;
}

HitResult RenderScene::FirstHit(const Vec3& origin_world, const Vec3& direction_world, double t_max) const {
  return impl_->Hit1(impl_->top, origin_world, direction_world, t_max);
}

HitResult RenderScene::FirstHitAlone(int object_index, const Vec3& origin_world, const Vec3& direction_world,
                                     double t_max) const {
  if (object_index < 0 || static_cast<size_t>(object_index) >= impl_->scene.objects.size()) {
    throw InputError("FirstHitAlone", "object_index",
                     "an index in [0, " + std::to_string(impl_->scene.objects.size()) + "), got " +
                         std::to_string(object_index));
  }
  return impl_->Hit1(impl_->instances[object_index].solo, origin_world, direction_world, t_max);
}

namespace {

// Adds the hits of `r` (one row of blocks) to `total`.
void MergeAlone(const AloneResult& r, AloneResult& total) {
  if (r.hit_pixels == 0) return;
  if (total.hit_pixels == 0) {
    total.x_min = r.x_min;
    total.x_max = r.x_max;
    total.y_min = r.y_min;
    total.y_max = r.y_max;
  } else {
    total.x_min = std::min(total.x_min, r.x_min);
    total.x_max = std::max(total.x_max, r.x_max);
    total.y_min = std::min(total.y_min, r.y_min);
    total.y_max = std::max(total.y_max, r.y_max);
  }
  total.hit_pixels += r.hit_pixels;
  total.hit_pixels_in_image += r.hit_pixels_in_image;
}

}  // namespace

// One row of 4 x 4 blocks (pixel rows by .. by + 3) of RenderAlone's region.
void RenderScene::Impl::TraceAloneRow(const InstanceData& inst, const PixelRegion& region, int by,
                                      AloneResult& r) const {
  const int y_last = std::min(by + 3, region.y1 - 1);
  for (int bx = region.x0; bx < region.x1; bx += 4) {
    // Blocks whose rays all miss the object's bounds add nothing: skip 16
    // blocks at a time where the object cannot show, then single blocks.
    if ((bx - region.x0) % 64 == 0 && !MayShow(inst, bx, std::min(bx + 63, region.x1 - 1), by, y_last)) {
      bx += 60;
      continue;
    }
    if (!MayShow(inst, bx, std::min(bx + 3, region.x1 - 1), by, y_last)) continue;
    alignas(64) int valid[kLanes];
    alignas(64) RTCRayHit16 rh;
    alignas(64) float sx[kLanes], sy[kLanes];
    int px[kLanes], py[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      px[l] = bx + (l & 3);
      py[l] = by + (l >> 2);
      valid[l] = (px[l] < region.x1 && py[l] < region.y1) ? -1 : 0;
      sx[l] = static_cast<float>(px[l]);
      sy[l] = static_cast<float>(py[l]);
    }
    // The same rays as Render's pixel-centre pass, bit for bit.
    FillCameraRays(sx, sy, rh);
    Intersect(inst.solo, valid, rh, true);
    for (int l = 0; l < kLanes; ++l) {
      if (!valid[l] || rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
      if (r.hit_pixels == 0) {
        r.x_min = r.x_max = px[l];
        r.y_min = r.y_max = py[l];
      } else {
        r.x_min = std::min(r.x_min, px[l]);
        r.x_max = std::max(r.x_max, px[l]);
        r.y_min = std::min(r.y_min, py[l]);
        r.y_max = std::max(r.y_max, py[l]);
      }
      ++r.hit_pixels;
      if (px[l] >= 0 && px[l] < width && py[l] >= 0 && py[l] < height) ++r.hit_pixels_in_image;
    }
  }
}

AloneResult RenderScene::RenderAlone(int object_index, const PixelRegion& region) const {
  const Impl& s = *impl_;
  if (object_index < 0 || static_cast<size_t>(object_index) >= s.scene.objects.size()) {
    throw InputError("RenderAlone", "object_index",
                     "an index in [0, " + std::to_string(s.scene.objects.size()) + "), got " +
                         std::to_string(object_index));
  }
  const long long limit = 1LL << 24;  // far beyond any image: bounds float pixel coordinates exactly
  if (region.x1 < region.x0 || region.y1 < region.y0 || std::abs(static_cast<long long>(region.x0)) > limit ||
      std::abs(static_cast<long long>(region.x1)) > limit ||
      std::abs(static_cast<long long>(region.y0)) > limit ||
      std::abs(static_cast<long long>(region.y1)) > limit || region.Pixels() > kMaxImagePixels) {
    throw InputError("RenderAlone", "region",
                     "x0 <= x1, y0 <= y1, coordinates within +-2^24 and at most " +
                         std::to_string(kMaxImagePixels) + " pixels, got [" + std::to_string(region.x0) +
                         ", " + std::to_string(region.x1) + ") x [" + std::to_string(region.y0) + ", " +
                         std::to_string(region.y1) + ")");
  }
  AloneResult total;
  if (region.Pixels() == 0) return total;
  const int block_rows = (region.y1 - region.y0 + 3) / 4;
  std::vector<AloneResult> rows(block_rows);
  // A small region (a typical object's box) costs less than starting threads:
  // trace it on the calling thread (the result does not depend on it).
  const int threads = region.Pixels() < kAloneParallelPixels ? 1 : s.options.threads;
  const InstanceData& inst = s.instances[object_index];
  ParallelFor(block_rows, threads, [&](long long row) {
    s.TraceAloneRow(inst, region, region.y0 + 4 * static_cast<int>(row), rows[row]);
  });
  for (const AloneResult& r : rows) MergeAlone(r, total);
  return total;
}

}  // namespace cpsim::sim
