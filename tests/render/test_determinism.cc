// Determinism (docs/reliability.md, "Determinism"): equal inputs give equal
// bytes whatever the thread count, on a second render, and from a second
// RenderScene built from the same instance. The scene exercises every
// primitive, texture, light, soft shadows, environment shadows, an environment
// map, sensor noise and blur.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>

#include "sim/render/demo_scene.h"
#include "sim/render/renderer.h"

namespace cpsim::sim {
namespace {

SceneInstance HeavyScene() {
  SceneInstance s = DemoScene(120, 90);
  s.settings.samples_per_pixel = 4;
  s.settings.light_samples = 2;
  s.settings.ambient_occlusion = true;
  s.settings.noise_sigma = 0.02;
  s.settings.blur_sigma = 0.7;
  s.settings.write_normals = true;
  auto map = std::make_shared<ImageRgb>();
  map->width = 16;
  map->height = 8;
  for (int i = 0; i < 16 * 8; ++i) {
    map->rgb.push_back(0.1f + 0.05f * (i % 5));
    map->rgb.push_back(0.2f);
    map->rgb.push_back(0.3f - 0.02f * (i % 7));
  }
  s.environment.type = Environment::Type::kMap;
  s.environment.map = map;
  s.environment.rotation_y = 0.4;
  return s;
}

RenderedFrame RenderWith(const SceneInstance& s, int threads) {
  RenderOptions o;
  o.threads = threads;
  o.write_linear = true;
  return RenderScene(s, o).Render();
}

void ExpectIdentical(const RenderedFrame& a, const RenderedFrame& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  EXPECT_TRUE(a.rgb == b.rgb);
  EXPECT_TRUE(a.instance_id == b.instance_id);
  EXPECT_TRUE(a.visible_pixels == b.visible_pixels);
  // Bytes, not values: compares NaN/inf and signed zeros too.
  ASSERT_EQ(a.depth.size(), b.depth.size());
  EXPECT_EQ(0, std::memcmp(a.depth.data(), b.depth.data(), a.depth.size() * sizeof(float)));
  ASSERT_EQ(a.normals.size(), b.normals.size());
  EXPECT_EQ(0, std::memcmp(a.normals.data(), b.normals.data(), a.normals.size() * sizeof(float)));
  ASSERT_EQ(a.linear_rgb.size(), b.linear_rgb.size());
  EXPECT_EQ(0, std::memcmp(a.linear_rgb.data(), b.linear_rgb.data(), a.linear_rgb.size() * sizeof(float)));
  EXPECT_EQ(a.stats.shadow_rays, b.stats.shadow_rays);
}

TEST(Determinism, OneAndTwoThreadsGiveIdenticalBytes) {
  const SceneInstance s = HeavyScene();
  const RenderedFrame one = RenderWith(s, 1);
  const RenderedFrame two = RenderWith(s, 2);
  const RenderedFrame five = RenderWith(s, 5);  // more threads than cores
  ExpectIdentical(one, two);
  ExpectIdentical(one, five);
  EXPECT_GT(one.stats.shadow_rays, 0);
}

TEST(Determinism, RenderingTwiceGivesIdenticalBytes) {
  const SceneInstance s = HeavyScene();
  RenderOptions o;
  o.threads = 2;
  o.write_linear = true;
  const RenderScene rs(s, o);
  ExpectIdentical(rs.Render(), rs.Render());
  // A second scene built from the same instance (fresh tessellation and BVHs).
  ExpectIdentical(rs.Render(), RenderScene(s, o).Render());
}

TEST(Determinism, SeedAndFrameChangeTheNoise) {
  SceneInstance s = HeavyScene();
  const RenderedFrame a = RenderWith(s, 2);
  s.seed += 1;
  const RenderedFrame b = RenderWith(s, 2);
  s.seed -= 1;
  s.frame_index += 1;
  const RenderedFrame c = RenderWith(s, 2);
  EXPECT_FALSE(a.rgb == b.rgb);
  EXPECT_FALSE(a.rgb == c.rgb);
  // Geometry is not random.
  EXPECT_TRUE(a.instance_id == b.instance_id);
  EXPECT_EQ(0, std::memcmp(a.depth.data(), c.depth.data(), a.depth.size() * sizeof(float)));
}

}  // namespace
}  // namespace cpsim::sim
