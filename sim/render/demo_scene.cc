#include "sim/render/demo_scene.h"

#include <cmath>
#include <numbers>

namespace cpsim::sim {
namespace {

Primitive Prim(Primitive::Type type, const Vec3& at, int material) {
  Primitive p;
  p.type = type;
  p.object_from_primitive = Rigid3(Eigen::Quaterniond::Identity(), at);
  p.material_index = material;
  return p;
}

ObjectInstance Object(const std::string& category, int id, const Vec3& position, double yaw) {
  ObjectInstance o;
  o.category = category;
  o.instance_id = id;
  o.world_from_object = Rigid3(AxisAngle(Vec3::UnitY(), yaw), position);
  return o;
}

std::shared_ptr<const ImageRgb> LabelImage() {
  auto img = std::make_shared<ImageRgb>();
  img->width = 64;
  img->height = 32;
  img->rgb.resize(3 * 64 * 32);
  for (int y = 0; y < 32; ++y) {
    for (int x = 0; x < 64; ++x) {
      float* p = &img->rgb[3 * (y * 64 + x)];
      const bool border = x < 3 || x >= 61 || y < 3 || y >= 29;
      const bool letter = (x / 8) % 2 == 0 && y > 10 && y < 22;
      p[0] = border ? 0.05f : (letter ? 0.9f : 0.7f);
      p[1] = border ? 0.05f : (letter ? 0.8f : 0.1f);
      p[2] = border ? 0.3f : (letter ? 0.1f : 0.1f);
    }
  }
  return img;
}

// The camera: 35 degrees above the table, looking at the objects from 1.1 m.
void SetCamera(int width, int height, SceneInstance& s) {
  s.intrinsics.width = width;
  s.intrinsics.height = height;
  s.intrinsics.fx = s.intrinsics.fy = 0.9375 * width;
  s.intrinsics.cx = 0.5 * (width - 1);
  s.intrinsics.cy = 0.5 * (height - 1);
  const double elev = 35.0 * std::numbers::pi / 180.0;
  const Vec3 target(0, 0.06, 0);
  const Vec3 eye = target + 1.1 * Vec3(0.25, std::sin(elev), std::cos(elev)).normalized();
  const Mat3 world_from_cam_r = LookRotation(target - eye, Vec3::UnitY());
  s.cam_from_world = Rigid3(world_from_cam_r, eye).Inverse();
}

// Indices of the demo materials in SceneInstance::materials.
struct DemoMaterials {
  int table, wall, ceramic, glass_green, cardboard, rubber, metal, yellow;
};

// One material of every texture type (and plain ones).
DemoMaterials AddMaterials(SceneInstance& s) {
  auto mat = [&](const Vec3& albedo, double specular = 0.0, double shininess = 32.0) {
    Material m;
    m.albedo = albedo;
    m.specular = specular;
    m.shininess = shininess;
    s.materials.push_back(m);
    return static_cast<int>(s.materials.size() - 1);
  };
  DemoMaterials d{};
  d.table = mat(Vec3(0.6, 0.5, 0.4));
  s.materials[d.table].texture.type = Texture::Type::kChecker;
  s.materials[d.table].texture.scale = 0.1;
  s.materials[d.table].texture.color_a = Vec3(0.65, 0.55, 0.45);
  s.materials[d.table].texture.color_b = Vec3(0.35, 0.28, 0.22);
  d.wall = mat(Vec3(0.5, 0.55, 0.6));
  s.materials[d.wall].texture.type = Texture::Type::kStripes;
  s.materials[d.wall].texture.axis = Vec3::UnitX();
  s.materials[d.wall].texture.scale = 0.08;
  s.materials[d.wall].texture.color_a = Vec3(0.55, 0.6, 0.65);
  s.materials[d.wall].texture.color_b = Vec3(0.45, 0.5, 0.55);
  d.ceramic = mat(Vec3(0.8, 0.15, 0.1), 0.3, 64.0);
  d.glass_green = mat(Vec3(0.1, 0.45, 0.15), 0.4, 128.0);
  s.materials[d.glass_green].texture.type = Texture::Type::kLabelBands;
  s.materials[d.glass_green].texture.axis = Vec3::UnitY();
  s.materials[d.glass_green].texture.band_low = 0.25;
  s.materials[d.glass_green].texture.band_high = 0.55;
  s.materials[d.glass_green].texture.color_a = Vec3(0.9, 0.85, 0.7);
  d.cardboard = mat(Vec3(0.7, 0.6, 0.3));
  s.materials[d.cardboard].texture.type = Texture::Type::kImage;
  s.materials[d.cardboard].texture.image = LabelImage();
  d.rubber = mat(Vec3(0.2, 0.3, 0.8), 0.1, 16.0);
  s.materials[d.rubber].texture.type = Texture::Type::kNoise;
  s.materials[d.rubber].texture.scale = 0.02;
  s.materials[d.rubber].texture.noise_seed = 7;
  s.materials[d.rubber].texture.color_a = Vec3(0.1, 0.2, 0.7);
  s.materials[d.rubber].texture.color_b = Vec3(0.6, 0.8, 0.95);
  d.metal = mat(Vec3(0.6, 0.6, 0.62), 0.6, 200.0);
  d.yellow = mat(Vec3(0.85, 0.7, 0.1));
  return d;
}

// Background: table top and a backdrop.
void AddBackground(const DemoMaterials& m, SceneInstance& s) {
  using T = Primitive::Type;
  Primitive ground = Prim(T::kQuad, Vec3::Zero(), m.table);
  ground.half_extents = Vec3(1.5, 0, 1.5);
  s.background.push_back(ground);
  Primitive backdrop = Prim(T::kQuad, Vec3(0, 0.6, -0.6), m.wall);
  backdrop.object_from_primitive.rotation = AxisAngle(Vec3::UnitX(), std::numbers::pi / 2);
  backdrop.half_extents = Vec3(1.5, 0, 0.6);
  s.background.push_back(backdrop);
  s.ground_plane = Plane{Vec3::Zero(), Vec3::UnitY()};
}

// The targets: a mug (body and handle), a bottle (body, shoulder, neck with a
// rounded cap) and a cereal box with the image label; ids from `id`.
void AddTargets(const DemoMaterials& m, int& id, SceneInstance& s) {
  using T = Primitive::Type;
  {  // Mug: body and handle.
    ObjectInstance o = Object("cup", id++, Vec3(0.0, 0.05, 0.05), 0.4);
    Primitive body = Prim(T::kCylinder, Vec3::Zero(), m.ceramic);
    body.radius = 0.04;
    body.half_height = 0.05;
    o.parts.push_back(body);
    Primitive handle = Prim(T::kTorus, Vec3(0.05, 0, 0), m.ceramic);
    handle.object_from_primitive.rotation = AxisAngle(Vec3::UnitX(), std::numbers::pi / 2);
    handle.radius = 0.025;
    handle.minor_radius = 0.007;
    o.parts.push_back(handle);
    o.dims = Vec3(0.04 + 0.05 + 0.032, 0.1, 0.08);
    s.objects.push_back(o);
  }
  {  // Bottle: body, shoulder, neck with a rounded cap.
    ObjectInstance o = Object("bottle", id++, Vec3(-0.18, 0.12, -0.05), 0.0);
    Primitive body = Prim(T::kCylinder, Vec3(0, -0.03, 0), m.glass_green);
    body.radius = 0.035;
    body.half_height = 0.09;
    o.parts.push_back(body);
    Primitive shoulder = Prim(T::kFrustum, Vec3(0, 0.08, 0), m.glass_green);
    shoulder.radius = 0.035;
    shoulder.radius_top = 0.012;
    shoulder.half_height = 0.02;
    o.parts.push_back(shoulder);
    Primitive neck = Prim(T::kCapsule, Vec3(0, 0.11, 0), m.metal);
    neck.radius = 0.012;
    neck.half_height = 0.0;
    o.parts.push_back(neck);
    o.dims = Vec3(0.07, 0.24, 0.07);
    s.objects.push_back(o);
  }
  {  // Cereal box with the image label.
    ObjectInstance o = Object("cereal_box", id++, Vec3(0.2, 0.1, -0.12), -0.5);
    Primitive box = Prim(T::kBox, Vec3::Zero(), m.cardboard);
    box.half_extents = Vec3(0.075, 0.1, 0.025);
    o.parts.push_back(box);
    o.dims = Vec3(0.15, 0.2, 0.05);
    s.objects.push_back(o);
  }
}

// The distractors (not targets): a ball, a cone, a lying capsule and a
// tetrahedron mesh; ids from `id`.
void AddDistractors(const DemoMaterials& m, int& id, SceneInstance& s) {
  using T = Primitive::Type;
  {  // Ball.
    ObjectInstance o = Object("ball", id++, Vec3(0.16, 0.035, 0.14), 0.0);
    o.is_target = false;
    Primitive ball = Prim(T::kSphere, Vec3::Zero(), m.rubber);
    ball.radius = 0.035;
    o.parts.push_back(ball);
    o.dims = Vec3(0.07, 0.07, 0.07);
    s.objects.push_back(o);
  }
  {  // Cone and a lying capsule.
    ObjectInstance o = Object("toy", id++, Vec3(-0.12, 0.03, 0.16), 0.3);
    o.is_target = false;
    Primitive cone = Prim(T::kFrustum, Vec3(0, 0, 0), m.yellow);
    cone.radius = 0.03;
    cone.radius_top = 0.0;
    cone.half_height = 0.03;
    o.parts.push_back(cone);
    // Cuboids of the toys: their exact bounds about the object origin (left at the
    // default 1 m cube they made the ground truth trace a 1 m box's projection,
    // partly behind the camera: 5 x 5 images of RenderAlone rays per toy).
    o.dims = Vec3(0.06, 0.06, 0.06);
    s.objects.push_back(o);
    ObjectInstance c = Object("toy", id++, Vec3(-0.02, 0.015, 0.22), 1.2);
    c.is_target = false;
    Primitive cap = Prim(T::kCapsule, Vec3::Zero(), m.metal);
    cap.object_from_primitive.rotation = AxisAngle(Vec3::UnitZ(), std::numbers::pi / 2);
    cap.radius = 0.015;
    cap.half_height = 0.03;
    c.parts.push_back(cap);
    c.dims = Vec3(2 * (0.03 + 0.015), 0.03, 0.03);  // lying along x
    s.objects.push_back(c);
  }
  {  // A mesh: tetrahedron, flat shaded.
    auto mesh = std::make_shared<TriangleMesh>();
    mesh->positions = {{0, 1, 0}, {-0.9f, -0.5f, 0.5f}, {0.9f, -0.5f, 0.5f}, {0, -0.5f, -1}};
    mesh->triangles = {{0, 1, 2}, {0, 2, 3}, {0, 3, 1}, {1, 3, 2}};
    ObjectInstance o = Object("toy", id++, Vec3(0.05, 0.025, -0.2), 0.7);
    o.is_target = false;
    Primitive p = Prim(T::kMesh, Vec3::Zero(), m.yellow);
    p.mesh = mesh;
    p.mesh_scale = Vec3(0.05, 0.05, 0.05);
    o.parts.push_back(p);
    // Centred on the origin: x in +-0.045, y in [-0.025, 0.05], z in [-0.05, 0.025].
    o.dims = Vec3(0.09, 0.1, 0.1);
    s.objects.push_back(o);
  }
}

// Lights (units: scene_instance.h): a directional key, a point and an area
// light; a uniform environment.
void AddLights(SceneInstance& s) {
  Light key;
  key.type = Light::Type::kDirectional;
  key.direction = Vec3(0.4, -1.0, -0.3).normalized();
  key.radiance = Vec3(3.0, 2.9, 2.7);
  key.angular_radius = 0.02;
  s.lights.push_back(key);
  Light point;
  point.type = Light::Type::kPoint;
  point.position = Vec3(-0.5, 0.6, 0.5);
  point.radius = 0.05;
  point.radiance = Vec3(0.3, 0.3, 0.35);
  s.lights.push_back(point);
  Light area;
  area.type = Light::Type::kArea;
  area.position = Vec3(0.3, 0.8, 0.3);
  area.edge_u = Vec3(0.2, 0, 0);
  area.edge_v = Vec3(0, 0, 0.2);  // edge_u x edge_v = -y: emits downwards
  area.radiance = Vec3(4.0, 4.0, 4.0);
  s.lights.push_back(area);
  s.environment.type = Environment::Type::kUniform;
  s.environment.color = Vec3(0.25, 0.27, 0.3);
}

}  // namespace

SceneInstance DemoScene(int width, int height) {
  SceneInstance s;
  s.scene_name = "render_demo";
  s.category = "mug";
  s.seed = 20220523;
  s.frame_index = 0;
  SetCamera(width, height, s);
  const DemoMaterials materials = AddMaterials(s);
  AddBackground(materials, s);
  int id = 1;
  AddTargets(materials, id, s);
  AddDistractors(materials, id, s);
  AddLights(s);
  s.settings.samples_per_pixel = 4;
  return s;
}

}  // namespace cpsim::sim
