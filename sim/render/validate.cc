// ValidateSceneInstance: every value the renderer reads, checked before any
// reaches Embree (bad input is an InputError, never a crash or a NaN).
#include <cmath>
#include <set>
#include <sstream>

#include "pipeline/core/error.h"
#include "sim/render/renderer.h"

namespace cpsim::sim {
namespace {

// Largest coordinate magnitude accepted, metres (float precision stays far below 1e-5 m).
constexpr double kMaxCoordinate = 1e4;

class Validator {
 public:
  explicit Validator(const SceneInstance& s) {
    std::ostringstream os;
    os << "scene '" << s.scene_name << "' frame " << s.frame_index;
    source_ = os.str();
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& expected) const {
    throw InputError(source_, "key '" + key + "'", expected);
  }

  static std::string Str(double v) {
    std::ostringstream os;
    os.precision(9);
    os << v;
    return os.str();
  }
  static std::string Str(const Vec3& v) {
    return "[" + Str(v.x()) + ", " + Str(v.y()) + ", " + Str(v.z()) + "]";
  }

  void Range(const std::string& key, double v, double lo, double hi) const {
    if (!std::isfinite(v) || v < lo || v > hi) {
      Fail(key, "a number in [" + Str(lo) + ", " + Str(hi) + "], got " + Str(v));
    }
  }
  void Positive(const std::string& key, double v, double hi = kMaxCoordinate) const {
    if (!std::isfinite(v) || !(v > 0.0) || v > hi) {
      Fail(key, "a positive number at most " + Str(hi) + ", got " + Str(v));
    }
  }
  void Finite(const std::string& key, const Vec3& v, double bound = kMaxCoordinate) const {
    if (!v.allFinite() || v.cwiseAbs().maxCoeff() > bound) {
      Fail(key, "three finite numbers of magnitude at most " + Str(bound) + ", got " + Str(v));
    }
  }
  void Color(const std::string& key, const Vec3& v, double hi) const {
    if (!v.allFinite() || v.minCoeff() < 0.0 || v.maxCoeff() > hi) {
      Fail(key, "a linear RGB colour with components in [0, " + Str(hi) + "], got " + Str(v));
    }
  }
  void NonZero(const std::string& key, const Vec3& v) const {
    Finite(key, v);
    if (!(v.norm() > 1e-12)) Fail(key, "a non-zero vector, got " + Str(v));
  }
  void Pose(const std::string& key, const Rigid3& t) const {
    if (!t.IsFinite() || t.translation.cwiseAbs().maxCoeff() > kMaxCoordinate) {
      Fail(key, "a finite rigid transform with translation of magnitude at most " + Str(kMaxCoordinate) +
                    ", got " + t.ToString());
    }
  }
  void Image(const std::string& key, const std::shared_ptr<const ImageRgb>& image) const {
    if (!image) Fail(key, "an image (got none)");
    if (image->width < 1 || image->height < 1 || image->width > kMaxImageSide ||
        image->height > kMaxImageSide) {
      Fail(key, "an image of 1 to " + std::to_string(kMaxImageSide) + " pixels per side, got " +
                    std::to_string(image->width) + "x" + std::to_string(image->height));
    }
    if (image->rgb.size() != 3ull * image->width * image->height) {
      Fail(key + ".rgb", "3 * width * height = " + std::to_string(3ull * image->width * image->height) +
                             " floats, got " + std::to_string(image->rgb.size()));
    }
    for (size_t i = 0; i < image->rgb.size(); ++i) {
      const float v = image->rgb[i];
      if (!std::isfinite(v) || v < 0.0f || v > 1e6f) {
        Fail(key + ".rgb", "finite non-negative linear values at most 1e6, got " + Str(v) + " at float " +
                               std::to_string(i));
      }
    }
  }

  void Materials(const std::vector<Material>& materials) const {
    for (size_t i = 0; i < materials.size(); ++i) {
      const Material& m = materials[i];
      const std::string k = "materials[" + std::to_string(i) + "]";
      Color(k + ".albedo", m.albedo, 1.0);
      Range(k + ".specular", m.specular, 0.0, 1.0);
      Range(k + ".shininess", m.shininess, 0.0, 1e5);
      const Texture& t = m.texture;
      const std::string tk = k + ".texture";
      Color(tk + ".color_a", t.color_a, 1.0);
      Color(tk + ".color_b", t.color_b, 1.0);
      switch (t.type) {
        case Texture::Type::kNone:
          break;
        case Texture::Type::kChecker:
        case Texture::Type::kNoise:
          Range(tk + ".scale", t.scale, 1e-6, kMaxCoordinate);
          break;
        case Texture::Type::kStripes:
          Range(tk + ".scale", t.scale, 1e-6, kMaxCoordinate);
          NonZero(tk + ".axis", t.axis);
          break;
        case Texture::Type::kLabelBands:
          NonZero(tk + ".axis", t.axis);
          Range(tk + ".band_low", t.band_low, 0.0, 1.0);
          Range(tk + ".band_high", t.band_high, t.band_low, 1.0);
          break;
        case Texture::Type::kImage:
          Image(tk + ".image", t.image);
          break;
      }
    }
  }

  void Part(const std::string& k, const Primitive& p, size_t num_materials) const {
    Pose(k + ".object_from_primitive", p.object_from_primitive);
    if (p.material_index < 0 || static_cast<size_t>(p.material_index) >= num_materials) {
      Fail(k + ".material_index", "an index into materials, in [0, " + std::to_string(num_materials) +
                                      "), got " + std::to_string(p.material_index));
    }
    switch (p.type) {
      case Primitive::Type::kBox:
        Positive(k + ".half_extents.x", p.half_extents.x());
        Positive(k + ".half_extents.y", p.half_extents.y());
        Positive(k + ".half_extents.z", p.half_extents.z());
        break;
      case Primitive::Type::kQuad:
        Positive(k + ".half_extents.x", p.half_extents.x());
        Positive(k + ".half_extents.z", p.half_extents.z());
        break;
      case Primitive::Type::kCylinder:
        Positive(k + ".radius", p.radius);
        Positive(k + ".half_height", p.half_height);
        break;
      case Primitive::Type::kFrustum:
        Range(k + ".radius", p.radius, 0.0, kMaxCoordinate);
        Range(k + ".radius_top", p.radius_top, 0.0, kMaxCoordinate);
        if (!(p.radius > 0.0 || p.radius_top > 0.0))
          Fail(k + ".radius", "radius or radius_top > 0, both are 0");
        Positive(k + ".half_height", p.half_height);
        break;
      case Primitive::Type::kSphere:
        Positive(k + ".radius", p.radius);
        break;
      case Primitive::Type::kTorus:
        Positive(k + ".radius", p.radius);
        Positive(k + ".minor_radius", p.minor_radius, p.radius);
        break;
      case Primitive::Type::kCapsule:
        Positive(k + ".radius", p.radius);
        Range(k + ".half_height", p.half_height, 0.0, kMaxCoordinate);
        break;
      case Primitive::Type::kMesh: {
        if (!p.mesh) Fail(k + ".mesh", "a triangle mesh (got none)");
        const TriangleMesh& m = *p.mesh;
        for (int a = 0; a < 3; ++a) Positive(k + ".mesh_scale", p.mesh_scale[a]);
        if (m.positions.empty() || m.triangles.empty()) {
          Fail(k + ".mesh", "at least one vertex and one triangle, got " +
                                std::to_string(m.positions.size()) + " vertices and " +
                                std::to_string(m.triangles.size()) + " triangles");
        }
        if (m.positions.size() >= (1ull << 31) || m.triangles.size() >= (1ull << 31)) {
          Fail(k + ".mesh", "fewer than 2^31 vertices and triangles");
        }
        for (size_t i = 0; i < m.positions.size(); ++i) {
          const Vec3 v = m.positions[i].cast<double>().cwiseProduct(p.mesh_scale);
          if (!v.allFinite() || v.cwiseAbs().maxCoeff() > kMaxCoordinate) {
            Fail(k + ".mesh.positions[" + std::to_string(i) + "]",
                 "finite coordinates of magnitude at most " + Str(kMaxCoordinate) + " after mesh_scale");
          }
        }
        if (!m.normals.empty() && m.normals.size() != m.positions.size()) {
          Fail(k + ".mesh.normals", "none or one per vertex (" + std::to_string(m.positions.size()) +
                                        "), got " + std::to_string(m.normals.size()));
        }
        for (size_t i = 0; i < m.normals.size(); ++i) {
          if (!m.normals[i].allFinite() || !(m.normals[i].norm() > 1e-12f)) {
            Fail(k + ".mesh.normals[" + std::to_string(i) + "]", "a finite non-zero normal");
          }
        }
        if (!m.uvs.empty() && m.uvs.size() != m.positions.size()) {
          Fail(k + ".mesh.uvs", "none or one per vertex (" + std::to_string(m.positions.size()) + "), got " +
                                    std::to_string(m.uvs.size()));
        }
        for (size_t i = 0; i < m.uvs.size(); ++i) {
          if (!m.uvs[i].allFinite() || m.uvs[i].cwiseAbs().maxCoeff() > 1e6f) {
            Fail(k + ".mesh.uvs[" + std::to_string(i) + "]", "finite texture coordinates");
          }
        }
        for (size_t i = 0; i < m.triangles.size(); ++i) {
          for (int c = 0; c < 3; ++c) {
            if (m.triangles[i][c] >= m.positions.size()) {
              Fail(k + ".mesh.triangles[" + std::to_string(i) + "]",
                   "vertex indices below " + std::to_string(m.positions.size()) + ", got " +
                       std::to_string(m.triangles[i][c]));
            }
          }
        }
        break;
      }
    }
  }

  void Lights(const std::vector<Light>& lights) const {
    for (size_t i = 0; i < lights.size(); ++i) {
      const Light& l = lights[i];
      const std::string k = "lights[" + std::to_string(i) + "]";
      Color(k + ".radiance", l.radiance, 1e15);
      switch (l.type) {
        case Light::Type::kDirectional:
          NonZero(k + ".direction", l.direction);
          Range(k + ".angular_radius", l.angular_radius, 0.0, 1.0);
          break;
        case Light::Type::kPoint:
          Finite(k + ".position", l.position);
          Range(k + ".radius", l.radius, 0.0, kMaxCoordinate);
          break;
        case Light::Type::kArea:
          Finite(k + ".position", l.position);
          Finite(k + ".edge_u", l.edge_u);
          Finite(k + ".edge_v", l.edge_v);
          if (!(l.edge_u.cross(l.edge_v).norm() > 1e-12)) {
            Fail(k + ".edge_u", "edge_u and edge_v spanning a rectangle of non-zero area");
          }
          break;
      }
    }
  }

  void Env(const Environment& e) const {
    Color("environment.color", e.color, 1e6);
    Range("environment.rotation_y", e.rotation_y, -1e3, 1e3);
    if (e.type == Environment::Type::kMap) Image("environment.map", e.map);
  }

  void Settings(const RenderSettings& s) const {
    if (s.samples_per_pixel < 1 || s.samples_per_pixel > 4096) {
      Fail("settings.samples_per_pixel",
           "an integer in [1, 4096], got " + std::to_string(s.samples_per_pixel));
    }
    if (s.light_samples < 1 || s.light_samples > 256) {
      Fail("settings.light_samples", "an integer in [1, 256], got " + std::to_string(s.light_samples));
    }
    if (!std::isfinite(s.exposure) || !(s.exposure > 0.0) || s.exposure > 1e9) {
      Fail("settings.exposure", "a positive finite multiplier, got " + Str(s.exposure));
    }
    Range("settings.noise_sigma", s.noise_sigma, 0.0, 1.0);
    Range("settings.blur_sigma", s.blur_sigma, 0.0, 64.0);
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

}  // namespace

void ValidateSceneInstance(const SceneInstance& s) {
  Validator v(s);
  s.intrinsics.Check(v.source(), "intrinsics");
  v.Pose("cam_from_world", s.cam_from_world);
  v.Settings(s.settings);
  v.Materials(s.materials);
  std::set<int> ids;
  for (size_t i = 0; i < s.objects.size(); ++i) {
    const ObjectInstance& o = s.objects[i];
    const std::string k = "objects[" + std::to_string(i) + "]";
    if (o.instance_id < 1)
      v.Fail(k + ".instance_id", "an id >= 1 (0 is the background), got " + std::to_string(o.instance_id));
    if (!ids.insert(o.instance_id).second) {
      v.Fail(k + ".instance_id",
             "an id unique in the frame, got " + std::to_string(o.instance_id) + " twice");
    }
    v.Pose(k + ".world_from_object", o.world_from_object);
    if (o.parts.empty()) v.Fail(k + ".parts", "at least one primitive");
    for (size_t j = 0; j < o.parts.size(); ++j) {
      v.Part(k + ".parts[" + std::to_string(j) + "]", o.parts[j], s.materials.size());
    }
  }
  for (size_t j = 0; j < s.background.size(); ++j) {
    v.Part("background[" + std::to_string(j) + "]", s.background[j], s.materials.size());
  }
  v.Lights(s.lights);
  v.Env(s.environment);
}

}  // namespace cpsim::sim
