// SceneInstance: everything the renderer needs for one frame, fully sampled
// (no randomness left). The contract between sim/scene (which samples it from a
// scene file, a seed and a frame index) and sim/render (which traces it).
//
// Frames and units: metres; world frame y up with the ground/table plane at
// y = 0; object frames are the objects' cuboid frames (Objectron: +y up, +z
// front, centre of the cuboid at the origin, docs/reference.md#keypoint-order); the camera is OpenCV
// (x right, y down, z forward).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/camera.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim::sim {

// A triangle mesh in its own frame (shared between instances, never modified).
struct TriangleMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> normals;  // per vertex; empty = flat shading
  std::vector<Eigen::Vector2f> uvs;      // per vertex; empty = none
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

// A linear-RGB float image (for image textures and environment maps).
struct ImageRgb {
  int width = 0;
  int height = 0;
  std::vector<float> rgb;  // row-major, 3 floats per pixel, linear
};

// Surface pattern evaluated in the primitive's local frame (or mesh uv).
struct Texture {
  enum class Type { kNone, kChecker, kStripes, kNoise, kLabelBands, kImage };
  Type type = Type::kNone;
  Vec3 color_a = Vec3(0.8, 0.8, 0.8);  // linear RGB, [0, 1]
  Vec3 color_b = Vec3(0.2, 0.2, 0.2);
  double scale = 0.05;        // pattern period, metres (checker, stripes, noise)
  Vec3 axis = Vec3::UnitY();  // stripe / label-band direction (local frame)
  double band_low = 0.3;      // label band: fraction of the local extent along `axis`
  double band_high = 0.7;
  std::uint64_t noise_seed = 0;
  std::shared_ptr<const ImageRgb> image;  // kImage: mapped by uv or planar on local xz
};

// Lambert plus a Blinn-Phong specular lobe (energy-normalised).
struct Material {
  Vec3 albedo = Vec3(0.7, 0.7, 0.7);  // linear RGB diffuse reflectance, [0, 1]
  Texture texture;                    // modulates albedo (replaces it where defined)
  double specular = 0.0;              // specular weight, [0, 1]
  double shininess = 32.0;            // Blinn-Phong exponent
};

// Geometric primitive in a local frame placed by object_from_primitive.
// Local conventions (metres):
//   kBox:      centred box with half extents `half_extents`.
//   kCylinder: capped, axis local y, radius `radius`, y in [-half_height, half_height].
//   kFrustum:  capped cone/frustum, axis local y, `radius` at y = -half_height,
//              `radius_top` at y = +half_height (radius_top = 0: a cone).
//   kSphere:   centred sphere of radius `radius`.
//   kTorus:    axis local y, ring in the local xz plane: major radius `radius`,
//              tube radius `minor_radius`.
//   kCapsule:  axis local y, segment y in [-half_height, half_height], radius `radius`.
//   kQuad:     rectangle in the local xz plane (normal +y), half extents
//              half_extents.x() and half_extents.z(); one-sided normal, two-sided hit.
//   kMesh:     `mesh` in the local frame, scaled by `mesh_scale` per axis.
struct Primitive {
  enum class Type { kBox, kCylinder, kFrustum, kSphere, kTorus, kCapsule, kQuad, kMesh };
  Type type = Type::kBox;
  Rigid3 object_from_primitive;
  Vec3 half_extents = Vec3(0.5, 0.5, 0.5);
  double radius = 0.5;
  double radius_top = 0.5;
  double minor_radius = 0.1;
  double half_height = 0.5;
  std::shared_ptr<const TriangleMesh> mesh;
  Vec3 mesh_scale = Vec3::Ones();
  int material_index = 0;  // into SceneInstance::materials
};

// One object (target or distractor), built from primitives in its cuboid frame.
struct ObjectInstance {
  std::string category;
  int instance_id = 1;  // >= 1, unique in the frame; 0 is reserved for the background
  bool is_target = true;
  Symmetry symmetry;
  Rigid3 world_from_object;
  Vec3 dims = Vec3::Ones();                        // exact cuboid size from the primitives' geometry
  std::vector<Primitive> parts;                    // in the object (cuboid) frame
  Plane supporting_plane;                          // world frame
  OrderedJson attributes = OrderedJson::object();  // category-specific (hinge angle, mug, ...)
};

// Light units (linear RGB, arbitrary but consistent; the pixel value before
// exposure is outgoing radiance, so a Lambert surface of albedo a receiving
// irradiance E shows a * E / pi):
//   kDirectional: `radiance` is the irradiance E on a surface facing the light;
//   kPoint:       `radiance` is the intensity I, E = I cos(theta) / d^2;
//   kArea:        `radiance` is the emitted radiance L, E = integral of L cos dw;
//   Environment:  `color` is radiance L; an unoccluded upward Lambert surface under
//                 a uniform environment shows a * L.
// With these, E ~ 3 for the key light and L ~ 0.3 for the environment gives a
// well-exposed image at exposure 1.
struct Light {
  enum class Type { kDirectional, kPoint, kArea };
  Type type = Type::kDirectional;
  Vec3 radiance = Vec3(3.0, 3.0, 3.0);                 // E (directional), I (point), L (area): see above
  Vec3 direction = Vec3(0.3, -1.0, 0.2).normalized();  // kDirectional: direction light travels
  double angular_radius = 0.0;    // kDirectional: > 0 gives soft shadows (sun disc), radians
  Vec3 position = Vec3(0, 2, 0);  // kPoint: position; kArea: one corner
  double radius = 0.0;            // kPoint: > 0 is a spherical light with soft shadows
  Vec3 edge_u = Vec3(0.5, 0, 0);  // kArea: rectangle corner + s*edge_u + t*edge_v, emits
  Vec3 edge_v = Vec3(0, 0, 0.5);  //        on the side of edge_u x edge_v
};

struct Environment {
  enum class Type { kUniform, kMap };
  Type type = Type::kUniform;
  Vec3 color = Vec3(0.2, 0.2, 0.22);    // linear RGB radiance (kUniform), multiplier (kMap)
  std::shared_ptr<const ImageRgb> map;  // kMap: equirectangular, +y up, u = atan2(x, -z)
  double rotation_y = 0.0;              // radians
  bool visible = true;                  // seen directly where primary rays escape
};

struct RenderSettings {
  int samples_per_pixel = 4;  // stratified (sqrt x sqrt when square, else 1D-stratified)
  bool shadows = true;
  int light_samples = 1;  // shadow rays per area/soft light per camera sample
  bool ambient_occlusion = false;
  double exposure = 1.0;     // linear multiplier before the sRGB transfer
  double noise_sigma = 0.0;  // sensor noise, standard deviation in [0, 1] sRGB units
  double blur_sigma = 0.0;   // Gaussian blur, pixels (0 = none)
  bool write_normals = false;
};

struct SceneInstance {
  std::string scene_name;
  std::string category;  // target category
  std::uint64_t seed = 0;
  long long frame_index = 0;
  long long sequence_index = -1;
  Intrinsics intrinsics;
  Rigid3 cam_from_world;
  std::vector<Material> materials;
  std::vector<ObjectInstance> objects;
  // Background geometry (ground/table plane, backdrop), world frame, instance id 0.
  std::vector<Primitive> background;
  Plane ground_plane;  // world frame (y = 0, normal +y)
  std::vector<Light> lights;
  Environment environment;
  RenderSettings settings;
};

}  // namespace cpsim::sim
