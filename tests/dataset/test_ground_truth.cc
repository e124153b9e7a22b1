// Ground-truth visibility on an unbounded sensor (docs/formats.md, "Objects"):
// visible_fraction, truncation_fraction and bbox_amodal of an object that
// reaches far beyond the image are exact, checked against pixel-centre counts
// of its analytic projection; an object with a corner behind the camera is
// flagged as approximate.
#include <gtest/gtest.h>

#include <cmath>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "sim/dataset/ground_truth.h"
#include "sim/scene/categories.h"
#include "sim/scene/sampler.h"
#include "sim/scene/scene_spec.h"
#include "tests/render/render_test_util.h"

namespace cpsim::sim {
namespace {

constexpr double kF = 100.0;

// Number of integers i with lo <= i <= hi (pixel centres lie at integer coordinates).
long long IntegersIn(double lo, double hi) {
  return std::max(0LL, static_cast<long long>(std::floor(hi)) - static_cast<long long>(std::ceil(lo)) + 1);
}

// A camera-facing rectangle at depth z whose projection spans [x0, x1] x [y0, y1] pixels.
ObjectInstance FacingRectangle(const SceneInstance& s, int id, double x0, double x1, double y0, double y1,
                               double z) {
  const Intrinsics& k = s.intrinsics;
  const double X0 = (x0 - k.cx) * z / kF, X1 = (x1 - k.cx) * z / kF;
  const double Y0 = (y0 - k.cy) * z / kF, Y1 = (y1 - k.cy) * z / kF;
  const Vec3 centre(0.5 * (X0 + X1), 0.5 * (Y0 + Y1), z);
  // Local x along world x, local z (= x cross normal) along world y: half extents in x and y.
  const Primitive quad =
      testing::Quad(Vec3::Zero(), -Vec3::UnitZ(), Vec3::UnitX(), 0.5 * (X1 - X0), 0.5 * (Y1 - Y0));
  ObjectInstance o = testing::Object(id, Rigid3(Eigen::Quaterniond::Identity(), centre), quad);
  o.dims = Vec3(X1 - X0, Y1 - Y0, 1e-4);
  return o;
}

TEST(GroundTruth, VisibleFractionOfAnObjectReachingThreeImagesBeyondTheImageIsExact) {
  SceneInstance s = testing::EmptyScene(200, 100, kF);
  // Spans x in [-700.3, 150.6]: 3.5 image widths to the left of the image (the
  // former clip at two image sizes, x = -400, counted only 550 of its 851 columns).
  const double x0 = -700.3, x1 = 150.6, y0 = 20.2, y1 = 80.7;
  s.objects.push_back(FacingRectangle(s, 1, x0, x1, y0, y1, 2.0));
  const RenderScene rs(s);
  const RenderedFrame frame = rs.Render();
  const FrameAnnotation f = ComputeGroundTruth(s, rs, frame);
  ASSERT_EQ(f.objects.size(), 1u);
  const ObjectAnnotation& a = f.objects[0];
  const long long rows = IntegersIn(y0, y1);
  const long long total = IntegersIn(x0, x1) * rows;
  const long long inside = IntegersIn(0.0, x1) * rows;
  ASSERT_GT(total, 2 * inside);  // most of it lies outside the image
  EXPECT_EQ(a.visible_pixels, inside);
  EXPECT_TRUE(a.visibility_exact);
  EXPECT_DOUBLE_EQ(a.visible_fraction, static_cast<double>(inside) / static_cast<double>(total));
  EXPECT_DOUBLE_EQ(a.truncation_fraction, 1.0 - static_cast<double>(inside) / static_cast<double>(total));
  EXPECT_DOUBLE_EQ(a.bbox_amodal.x_min, std::ceil(x0));
  EXPECT_DOUBLE_EQ(a.bbox_amodal.x_max, std::floor(x1));
  // The clipped window of the fallback would have been wrong by more than 1.5x.
  const double clipped = static_cast<double>(inside) / static_cast<double>(IntegersIn(-400.0, x1) * rows);
  EXPECT_GT(clipped, 1.5 * a.visible_fraction);
}

TEST(GroundTruth, ObjectReachingBehindTheCameraIsFlaggedApproximate) {
  SceneInstance s = testing::EmptyScene(200, 100, kF);
  // A long slab along the optical axis from z = -1 (behind the camera) to z = 3.
  const Primitive slab = testing::Box(Vec3(0.3, 0.05, 2.0));
  ObjectInstance o = testing::Object(1, Rigid3(Eigen::Quaterniond::Identity(), Vec3(0.0, 0.4, 1.0)), slab);
  o.dims = Vec3(0.6, 0.1, 4.0);
  s.objects.push_back(o);
  s.objects.push_back(FacingRectangle(s, 2, 20.3, 60.6, 30.2, 59.7, 2.0));  // no pixel centre on an edge
  const RenderScene rs(s);
  const FrameAnnotation f = ComputeGroundTruth(s, rs, rs.Render());
  ASSERT_EQ(f.objects.size(), 2u);
  EXPECT_FALSE(f.objects[0].visibility_exact);
  EXPECT_TRUE(f.objects[1].visibility_exact);
  EXPECT_DOUBLE_EQ(f.objects[1].visible_fraction, 1.0);
}

// A frame without images traces its pixel-centre rays only where objects can
// be (RenderOptions::object_pixels_only): on frames of every category the
// annotation is the one of the full pass, byte for byte, for far fewer rays.
TEST(GroundTruth, ObjectPixelsOnlyGivesTheFullPassAnnotation) {
  long long rays_full = 0, rays_only = 0;
  for (const std::string& category : CategoryNames()) {
    const SceneSpec spec = BuiltinScene(category);
    for (long long frame = 0; frame < 3; ++frame) {
      const SceneInstance instance = SampleFrame(spec, 11, frame);
      RenderOptions full;
      full.geometry_only = true;
      RenderOptions only = full;
      only.object_pixels_only = true;
      const RenderScene a(instance, full), b(instance, only);
      const RenderedFrame fa = a.Render(), fb = b.Render();
      EXPECT_EQ(fa.visible_pixels, fb.visible_pixels) << category << " " << frame;
      EXPECT_EQ(DumpJson(ToJson(ComputeGroundTruth(instance, a, fa))),
                DumpJson(ToJson(ComputeGroundTruth(instance, b, fb))))
          << category << " " << frame;
      rays_full += fa.stats.pixel_centre_rays;
      rays_only += fb.stats.pixel_centre_rays;
    }
  }
  // The objects of these scenes cover well under half of their images.
  EXPECT_LT(rays_only, rays_full / 2) << rays_only << " of " << rays_full;
}

// RenderAlone skips the pixel blocks that cannot show the object; its count
// inside the image is checked against an independent path: the full
// pixel-centre pass (no culling) of a scene holding that object alone, with
// the same camera (the same rays).
TEST(GroundTruth, AloneCountsMatchAFullPassOfTheObjectAlone) {
  long long checked = 0;
  for (const std::string& category : {std::string("mug"), std::string("chair"), std::string("bike")}) {
    const SceneSpec spec = BuiltinScene(category);
    for (long long frame = 0; frame < 4; ++frame) {
      const SceneInstance instance = SampleFrame(spec, 5, frame);
      const RenderScene scene(instance);
      const int w = instance.intrinsics.width, h = instance.intrinsics.height;
      for (size_t i = 0; i < instance.objects.size(); ++i) {
        SceneInstance alone = instance;
        alone.objects = {instance.objects[i]};
        alone.background.clear();
        RenderOptions full;
        full.geometry_only = true;
        const long long expected = RenderScene(alone, full).Render().visible_pixels[0];
        const AloneResult a = scene.RenderAlone(static_cast<int>(i), PixelRegion{-w, -h, 2 * w, 2 * h});
        EXPECT_EQ(a.hit_pixels_in_image, expected) << category << " frame " << frame << " object " << i;
        checked += expected > 0;
      }
    }
  }
  EXPECT_GT(checked, 12);
}

}  // namespace
}  // namespace cpsim::sim
