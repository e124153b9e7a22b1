// Bad input and the Embree device (docs/rendering.md, "Errors"): every bad
// value is an InputError whose one-line what() names the scene and the key;
// Embree errors abort through CPSIM_CHECK with Embree's message; awkward but
// valid scenes never produce NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>

#include "sim/render/embree_device.h"
#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

SceneInstance Valid() {
  SceneInstance s = testing::EmptyScene(16, 12);
  s.objects.push_back(testing::Object(1, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0, 0, 2)),
                                      testing::Box(Vec3(0.1, 0.1, 0.1))));
  Light l;
  s.lights.push_back(l);
  return s;
}

void ExpectInputError(const std::function<void(SceneInstance&)>& corrupt, const std::string& key) {
  SceneInstance s = Valid();
  corrupt(s);
  try {
    RenderScene rs(s);
    ADD_FAILURE() << "no InputError for " << key;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("scene 'render_test' frame 5"), std::string::npos) << what;
    EXPECT_NE(what.find(key), std::string::npos) << "expected key " << key << " in: " << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST(Inputs, BadSceneValuesNameTheirKey) {
  ExpectInputError([](SceneInstance& s) { s.objects[0].parts[0].half_extents.x() = -1; },
                   "objects[0].parts[0].half_extents.x");
  ExpectInputError([](SceneInstance& s) { s.objects[0].parts[0].material_index = 3; },
                   "objects[0].parts[0].material_index");
  ExpectInputError([](SceneInstance& s) { s.objects.push_back(s.objects[0]); }, "objects[1].instance_id");
  ExpectInputError([](SceneInstance& s) { s.objects[0].instance_id = 0; }, "objects[0].instance_id");
  ExpectInputError([](SceneInstance& s) { s.objects[0].parts.clear(); }, "objects[0].parts");
  ExpectInputError([](SceneInstance& s) { s.objects[0].world_from_object.translation.x() = NAN; },
                   "objects[0].world_from_object");
  ExpectInputError([](SceneInstance& s) { s.settings.samples_per_pixel = 0; }, "settings.samples_per_pixel");
  ExpectInputError([](SceneInstance& s) { s.settings.exposure = -1; }, "settings.exposure");
  ExpectInputError([](SceneInstance& s) { s.settings.noise_sigma = NAN; }, "settings.noise_sigma");
  ExpectInputError([](SceneInstance& s) { s.settings.light_samples = 1000; }, "settings.light_samples");
  ExpectInputError([](SceneInstance& s) { s.intrinsics.fx = 0; }, "intrinsics");
  ExpectInputError([](SceneInstance& s) { s.materials[0].albedo.y() = 1.5; }, "materials[0].albedo");
  ExpectInputError([](SceneInstance& s) { s.materials[0].texture.type = Texture::Type::kImage; },
                   "materials[0].texture.image");
  ExpectInputError(
      [](SceneInstance& s) {
        auto img = std::make_shared<ImageRgb>();
        img->width = 2;
        img->height = 2;
        img->rgb.assign(11, 0.5f);
        s.environment.type = Environment::Type::kMap;
        s.environment.map = img;
      },
      "environment.map.rgb");
  ExpectInputError([](SceneInstance& s) { s.lights[0].direction = Vec3::Zero(); }, "lights[0].direction");
  ExpectInputError(
      [](SceneInstance& s) {
        s.lights[0].type = Light::Type::kArea;
        s.lights[0].edge_v = s.lights[0].edge_u;
      },
      "lights[0].edge_u");
  ExpectInputError([](SceneInstance& s) { s.lights[0].radiance.x() = INFINITY; }, "lights[0].radiance");
  ExpectInputError(
      [](SceneInstance& s) {
        Primitive& p = s.objects[0].parts[0];
        p.type = Primitive::Type::kTorus;
        p.radius = 0.05;
        p.minor_radius = 0.06;
      },
      "objects[0].parts[0].minor_radius");
  ExpectInputError(
      [](SceneInstance& s) {
        auto mesh = std::make_shared<TriangleMesh>();
        mesh->positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
        mesh->triangles = {{0, 1, 3}};
        Primitive p;
        p.type = Primitive::Type::kMesh;
        p.mesh = mesh;
        s.background.push_back(p);
      },
      "background[0].mesh.triangles[0]");
  ExpectInputError(
      [](SceneInstance& s) {
        Primitive& p = s.objects[0].parts[0];
        p.type = Primitive::Type::kFrustum;
        p.radius = 0;
        p.radius_top = 0;
      },
      "objects[0].parts[0].radius");
}

TEST(Inputs, BadOptionsNameTheOption) {
  auto expect = [](const RenderOptions& o, const std::string& key) {
    try {
      o.Check();
      ADD_FAILURE() << "no InputError for " << key;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  RenderOptions o;
  o.tile_size = 6;
  expect(o, "tile_size");
  o = RenderOptions();
  o.threads = -1;
  expect(o, "threads");
  o = RenderOptions();
  o.build_quality = 3;
  expect(o, "build_quality");
  o = RenderOptions();
  o.shadow_bias = NAN;
  expect(o, "shadow_bias");
  o = RenderOptions();
  o.tessellation.max_deviation = -1;
  expect(o, "max_deviation");
  EmbreeDeviceOptions d;
  d.isa = "neon";
  EXPECT_THROW(d.Check(), InputError);
  d = EmbreeDeviceOptions();
  d.threads = -2;
  EXPECT_THROW(d.Check(), InputError);
  d = EmbreeDeviceOptions();
  d.threads = 2;
  d.isa = "avx2";
  EXPECT_EQ(d.ConfigString(), "verbose=0,threads=2,isa=avx2");
}

TEST(InputsDeathTest, EmbreeErrorsAbortWithTheirMessage) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(EmbreeErrorCallback(nullptr, RTC_ERROR_INVALID_ARGUMENT, "bad thing"),
               "Embree error RTC_ERROR_INVALID_ARGUMENT: bad thing");
  // A real Embree error raised through the process-wide device.
  EXPECT_DEATH(rtcNewGeometry(EmbreeDevice(), static_cast<RTCGeometryType>(12345)),
               "Embree error RTC_ERROR_");
}

TEST(InputsDeathTest, DeviceIsConfiguredOnceBeforeFirstUse) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  // In a fresh process: configuring before first use works, re-configuring the
  // same options works, different ones afterwards are refused (exit code 0 = all as expected).
  EXPECT_EXIT(
      {
        EmbreeDeviceOptions o;
        o.threads = 1;
        if (!ConfigureEmbreeDevice(o).ok()) std::exit(1);
        if (EmbreeDevice() == nullptr) std::exit(2);
        if (ConfigureEmbreeDevice(o).ToString() != "ok: ok") std::exit(3);
        o.threads = 2;
        const DeviceConfigResult r = ConfigureEmbreeDevice(o);
        if (r.ok() || r.status != DeviceConfigStatus::kAlreadyCreated) std::exit(4);
        if (r.message.find("threads=1") == std::string::npos) std::exit(6);
        if (r.ToString().rfind("already_created: the Embree device already exists", 0) != 0) std::exit(7);
        if (CurrentEmbreeDeviceOptions().threads != 1) std::exit(5);
        if (DeviceConfigResult().ok() || DeviceConfigResult().ToString() != "not_run: not run") std::exit(8);
        std::exit(0);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(Inputs, AwkwardScenesStayFinite) {
  SceneInstance s = testing::EmptyScene(40, 30, 30.0);
  s.materials[0].specular = 1.0;
  s.materials[0].shininess = 0.0;
  Material black;
  black.albedo = Vec3::Zero();
  s.materials.push_back(black);
  s.background.push_back(testing::Quad(Vec3(0, 0, 1), -Vec3::UnitZ(), Vec3::UnitX(), 3, 3));
  Primitive ball;
  ball.type = Primitive::Type::kSphere;
  ball.radius = 0.1;
  ball.material_index = 1;
  s.objects.push_back(testing::Object(1, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0, 0, 0.6)), ball));
  Light on_surface;  // a point light exactly on the quad
  on_surface.type = Light::Type::kPoint;
  on_surface.position = Vec3(0, 0, 1);
  s.lights.push_back(on_surface);
  Light inside;  // a spherical light containing the ball
  inside.type = Light::Type::kPoint;
  inside.position = Vec3(0, 0, 0.6);
  inside.radius = 0.3;
  s.lights.push_back(inside);
  Light edge_on;  // an area light in the quad's plane
  edge_on.type = Light::Type::kArea;
  edge_on.position = Vec3(0.2, 0.2, 1);
  edge_on.edge_u = Vec3(0.1, 0, 0);
  edge_on.edge_v = Vec3(0, 0.1, 0);
  s.lights.push_back(edge_on);
  Light grazing;
  grazing.type = Light::Type::kDirectional;
  grazing.direction = Vec3(1, 0, 0);
  grazing.angular_radius = 1.0;
  s.lights.push_back(grazing);
  s.settings.samples_per_pixel = 3;
  s.settings.ambient_occlusion = true;
  s.settings.write_normals = true;
  s.settings.exposure = 1e6;
  RenderOptions o;
  o.write_linear = true;
  const RenderedFrame f = RenderScene(s, o).Render();
  for (float v : f.linear_rgb) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f);
  for (float v : f.normals) ASSERT_TRUE(std::isfinite(v));
  for (float v : f.depth) ASSERT_TRUE(!std::isnan(v) && v > 0.0f);
}

}  // namespace
}  // namespace cpsim::sim
