// The frame sampler (sim/scene/sampler.h): purity, camera constraints, physical
// plausibility of the layout, purpose separation, sequences.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "pipeline/core/parallel.h"
#include "sim/scene/geometry.h"
#include "sim/scene/sampler.h"
#include "sim/scene/scene_spec.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {
namespace {

constexpr double kPi = std::numbers::pi;

std::string Digest(const SceneInstance& s) { return SceneInstanceToJson(s).dump(); }

Vec3 CameraCenter(const SceneInstance& s) { return s.cam_from_world.Inverse().translation; }

SceneSpec WithYaml(const std::string& extra, const std::string& category = "mug") {
  return ParseScene("version: 1\ncategory: " + category + "\n" + extra, "test.yaml");
}

TEST(Sampler, PureFunctionOfSceneSeedAndFrame) {
  const SceneSpec spec = BuiltinScene("mug");
  for (long long f = 0; f < 5; ++f) {
    EXPECT_EQ(Digest(SampleFrame(spec, 1, f)), Digest(SampleFrame(spec, 1, f)));
    EXPECT_NE(Digest(SampleFrame(spec, 1, f)), Digest(SampleFrame(spec, 1, f + 1)));
    EXPECT_NE(Digest(SampleFrame(spec, 1, f)), Digest(SampleFrame(spec, 2, f)));
  }
  // Same values from 2 threads in any order as from one thread in order.
  std::vector<std::string> serial(16), parallel(16);
  for (long long f = 0; f < 16; ++f) serial[static_cast<size_t>(f)] = Digest(SampleFrame(spec, 5, f));
  ParallelFor(16, 2,
              [&](long long f) { parallel[static_cast<size_t>(f)] = Digest(SampleFrame(spec, 5, 15 - f)); });
  std::reverse(parallel.begin(), parallel.end());
  EXPECT_EQ(serial, parallel);
  const SceneInstance s = SampleFrame(spec, 5, 3);
  EXPECT_EQ(s.seed, 5u);
  EXPECT_EQ(s.frame_index, 3);
  EXPECT_EQ(s.sequence_index, -1);
  EXPECT_EQ(s.category, "mug");
}

TEST(Sampler, RejectsNegativeFrameIndex) {
  EXPECT_THROW(SampleFrame(BuiltinScene("cup"), 0, -1), InputError);
}

// For every builtin scene, over many frames: the primary target fills 20-60% of
// the image height (its projected cuboid), is seen from 10-70 degrees of
// elevation, lies in front of the camera with its projected centre inside the
// image (within the jitter of the centre), and the camera is outside every object.
TEST(Sampler, CameraConstraintsOnEveryBuiltinScene) {
  for (const std::string& name : CategoryNames()) {
    SCOPED_TRACE(name);
    const SceneSpec spec = BuiltinScene(name);
    const Intrinsics& k = spec.image.ToIntrinsics();
    double fmin = 1, fmax = 0, emin = 90, emax = 0;
    for (long long f = 0; f < 40; ++f) {
      const SampledFrame sf = SampleFrameWithReport(spec, 11, f);
      const SceneInstance& s = sf.scene;
      ASSERT_FALSE(s.objects.empty());
      const ObjectInstance& t = s.objects[0];
      ASSERT_TRUE(t.is_target);
      EXPECT_TRUE(sf.report.camera_exact);
      const double frac = ProjectedHeightFraction(k, s.cam_from_world, t.world_from_object, t.dims);
      EXPECT_NEAR(frac, sf.report.requested_height_fraction, 1e-6);
      EXPECT_GE(frac, 0.2 - 1e-6);
      EXPECT_LE(frac, 0.6 + 1e-6);
      const Vec2 view = ViewpointDegrees(s.cam_from_world, t.world_from_object);
      EXPECT_GE(view.y(), 10.0 - 1e-9);
      EXPECT_LE(view.y(), 70.0 + 1e-9);
      const Vec3 centre_cam = s.cam_from_world * t.world_from_object.translation;
      EXPECT_GT(centre_cam.z(), 0.0);
      const Vec2 px = k.Project(centre_cam);
      EXPECT_TRUE(k.Contains(px));
      EXPECT_LE(std::abs(px.x() - 0.5 * (k.width - 1)), 0.1 * k.width + 1e-6);
      EXPECT_LE(std::abs(px.y() - 0.5 * (k.height - 1)), 0.1 * k.height + 1e-6);
      for (const ObjectInstance& o : s.objects) {
        EXPECT_FALSE(PointInBox(o.world_from_object, o.dims, CameraCenter(s), spec.camera.clearance - 1e-9));
      }
      fmin = std::min(fmin, frac);
      fmax = std::max(fmax, frac);
      emin = std::min(emin, view.y());
      emax = std::max(emax, view.y());
    }
    // The ranges are used, not just respected (40 uniform draws: the chance that
    // all miss a 20%-wide end of the range is 0.8^40 ~ 1e-4).
    EXPECT_LT(fmin, 0.28);
    EXPECT_GT(fmax, 0.52);
    EXPECT_LT(emin, 22.0);
    EXPECT_GT(emax, 58.0);
  }
}

// Objects stand upright on the ground plane and their exact cuboids never overlap.
TEST(Sampler, ObjectsRestOnThePlaneWithoutInterpenetration) {
  int pairs = 0, distractors = 0, targets = 0;
  for (const std::string& name : CategoryNames()) {
    SCOPED_TRACE(name);
    SceneSpec spec = BuiltinScene(name);
    spec.targets.count = IntRange{1, 3};
    spec.distractors.count = IntRange{2, 5};
    spec.targets.in_view = false;  // this test is about placement geometry only
    for (long long f = 0; f < 12; ++f) {
      const SampledFrame sf = SampleFrameWithReport(spec, 3, f);
      const SceneInstance& s = sf.scene;
      EXPECT_LE(sf.report.distractors_placed, sf.report.distractors_requested);
      EXPECT_EQ(static_cast<int>(s.objects.size()), sf.report.targets_placed + sf.report.distractors_placed);
      for (std::size_t i = 0; i < s.objects.size(); ++i) {
        const ObjectInstance& o = s.objects[i];
        EXPECT_EQ(o.instance_id, static_cast<int>(i) + 1);
        EXPECT_EQ(o.is_target, o.category == name);
        (o.is_target ? targets : distractors)++;
        // Upright: the object's y axis is world up; the cuboid's bottom face is at y = 0.
        EXPECT_TRUE(
            cpsim::testing::VecNear(o.world_from_object.rotation * Vec3::UnitY(), Vec3::UnitY(), 1e-12));
        double lowest = 1e300;
        for (const Vec3& corner : CuboidKeypoints(o.dims))
          lowest = std::min(lowest, (o.world_from_object * corner).y());
        EXPECT_NEAR(lowest, 0.0, 1e-12);
        EXPECT_NEAR(o.supporting_plane.SignedDistance(o.world_from_object * Vec3(0, -0.5 * o.dims.y(), 0)),
                    0.0, 1e-12);
        EXPECT_TRUE(cpsim::testing::VecNear(o.supporting_plane.normal, Vec3::UnitY(), 0.0));
        for (std::size_t j = i + 1; j < s.objects.size(); ++j) {
          const ObjectInstance& b = s.objects[j];
          EXPECT_FALSE(OrientedBoxesOverlap(o.world_from_object, o.dims, b.world_from_object, b.dims))
              << "objects " << i << " and " << j << " of frame " << f;
          ++pairs;
        }
      }
    }
  }
  EXPECT_GT(pairs, 500);
  EXPECT_GT(distractors, 300);
  EXPECT_GT(targets, 150);
}

// Independent re-computation of the occlusion bound: the projected box of every
// distractor nearer than the target covers at most max_occlusion of the
// target's projected box.
TEST(Sampler, OccludersRespectMaxOcclusion) {
  SceneSpec spec = BuiltinScene("laptop");
  spec.distractors.count = IntRange{4, 4};
  spec.distractors.occluder_probability = 1.0;
  spec.distractors.max_occlusion = 0.3;
  const Intrinsics k = spec.image.ToIntrinsics();
  int occluding = 0;
  for (long long f = 0; f < 30; ++f) {
    const SceneInstance s = SampleFrame(spec, 8, f);
    const ObjectInstance& t = s.objects[0];
    auto box = [&](const ObjectInstance& o, double* zmin) {
      Box2 b{1e300, 1e300, -1e300, -1e300};
      *zmin = 1e300;
      for (int i = 1; i < kNumKeypoints; ++i) {
        const Vec3 p =
            s.cam_from_world * (o.world_from_object * CuboidKeypoints(o.dims)[static_cast<size_t>(i)]);
        *zmin = std::min(*zmin, p.z());
        const Vec2 px = k.Project(p);
        b = Box2{std::min(b.x_min, px.x()), std::min(b.y_min, px.y()), std::max(b.x_max, px.x()),
                 std::max(b.y_max, px.y())};
      }
      return b;
    };
    double tz;
    const Box2 tb = box(t, &tz);
    for (const ObjectInstance& o : s.objects) {
      if (o.is_target) continue;
      double oz;
      const Box2 ob = box(o, &oz);
      const double w = std::max(0.0, std::min(tb.x_max, ob.x_max) - std::max(tb.x_min, ob.x_min));
      const double h = std::max(0.0, std::min(tb.y_max, ob.y_max) - std::max(tb.y_min, ob.y_min));
      const double covered = w * h / (tb.Width() * tb.Height());
      EXPECT_LE(covered, 0.3 + 1e-9);
      if (covered > 0.02) ++occluding;
    }
  }
  EXPECT_GT(occluding, 20);  // occluders do overlap the target, partially
}

// Changing one aspect of the scene changes only what depends on it.
TEST(Sampler, PurposesAreIndependent) {
  const SceneSpec base = BuiltinScene("mug");
  SceneSpec more_lights = base;
  more_lights.lights.count = IntRange{5, 8};
  SceneSpec other_materials = base;
  other_materials.materials.base.value = Range{0.1, 0.2};
  other_materials.materials.base.textures = Weights{{"checker", 1.0}};
  SceneSpec no_distractors = base;
  no_distractors.distractors.count = IntRange{0, 0};
  for (long long f = 0; f < 8; ++f) {
    const SceneInstance a = SampleFrame(base, 4, f);
    const SceneInstance b = SampleFrame(more_lights, 4, f);
    const SceneInstance c = SampleFrame(other_materials, 4, f);
    const SceneInstance d = SampleFrame(no_distractors, 4, f);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    ASSERT_EQ(a.objects.size(), c.objects.size());
    EXPECT_NE(a.lights.size(), b.lights.size());
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      const OrderedJson ja = SceneInstanceToJson(a).at("objects").at(i);
      EXPECT_EQ(ja, SceneInstanceToJson(b).at("objects").at(i));  // lights changed, objects not
      EXPECT_EQ(ja, SceneInstanceToJson(c).at("objects").at(i));  // materials changed, objects not
    }
    EXPECT_TRUE(cpsim::testing::PosesNear(a.cam_from_world, b.cam_from_world, 0.0, 0.0));
    EXPECT_TRUE(cpsim::testing::PosesNear(a.cam_from_world, d.cam_from_world, 0.0, 0.0));
    EXPECT_NE(SceneInstanceToJson(a).at("materials"), SceneInstanceToJson(c).at("materials"));
    // Without distractors the targets (shapes and poses) are unchanged.
    for (std::size_t i = 0; i < d.objects.size(); ++i) {
      EXPECT_EQ(SceneInstanceToJson(d).at("objects").at(i), SceneInstanceToJson(a).at("objects").at(i));
    }
  }
}

// Several target instances: all placed, all of the target category, apart.
TEST(Sampler, MultipleTargetsForNmsTests) {
  const SceneSpec spec = WithYaml(
      "targets: {count: 4, gap: [0.01, 0.05], in_view: false}\ndistractors: {count: 0}\n"
      "camera: {height_fraction: [0.2, 0.3]}\n",
      "cup");
  for (long long f = 0; f < 10; ++f) {
    const SampledFrame sf = SampleFrameWithReport(spec, 0, f);
    EXPECT_EQ(sf.report.targets_requested, 4);
    EXPECT_EQ(sf.report.targets_placed, 4);
    EXPECT_EQ(sf.scene.objects.size(), 4u);
    for (const ObjectInstance& o : sf.scene.objects) {
      EXPECT_TRUE(o.is_target);
      EXPECT_EQ(o.category, "cup");
      EXPECT_EQ(o.symmetry.type, Symmetry::Type::kContinuousY);
    }
  }
}

// Lights: the irradiance the lights deliver at the target's centre sums to the
// drawn total (directional E; point I / d^2; area L A / d^2 for a small source).
TEST(Sampler, LightsDeliverTheRequestedIrradiance) {
  const SceneSpec spec = WithYaml("lights: {count: [1, 4], irradiance: [2, 4], area_size: 0.05}\n");
  for (long long f = 0; f < 30; ++f) {
    const SceneInstance s = SampleFrame(spec, 0, f);
    const Vec3 ct = s.objects[0].world_from_object.translation;
    double e = 0.0;
    ASSERT_GE(s.lights.size(), 1u);
    ASSERT_LE(s.lights.size(), 4u);
    for (const Light& l : s.lights) {
      if (l.type == Light::Type::kDirectional) {
        e += l.radiance.mean();
        EXPECT_LT(l.direction.y(), 0.0);  // shining down
      } else if (l.type == Light::Type::kPoint) {
        e += l.radiance.mean() / (l.position - ct).squaredNorm();
      } else {
        const Vec3 c = l.position + 0.5 * (l.edge_u + l.edge_v);
        const Vec3 n = l.edge_u.cross(l.edge_v).normalized();
        EXPECT_GT(n.dot(ct - c), 0.0);  // emitting toward the target
        e += l.radiance.mean() * l.edge_u.cross(l.edge_v).norm() / (c - ct).squaredNorm();
      }
    }
    EXPECT_GE(e, 2.0 - 1e-9);
    EXPECT_LE(e, 4.0 + 1e-9);
  }
}

TEST(Sampler, MaterialsAndBackgroundAreConsistent) {
  for (const std::string& name : CategoryNames()) {
    const SceneSpec spec = BuiltinScene(name);
    for (long long f = 0; f < 10; ++f) {
      const SceneInstance s = SampleFrame(spec, 2, f);
      auto check = [&](const Primitive& p) {
        ASSERT_GE(p.material_index, 0);
        ASSERT_LT(p.material_index, static_cast<int>(s.materials.size()));
        const Material& m = s.materials[static_cast<size_t>(p.material_index)];
        EXPECT_TRUE((m.albedo.array() >= 0.0).all() && (m.albedo.array() <= 1.0).all());
        if (m.texture.type == Texture::Type::kImage) {
          EXPECT_TRUE(m.texture.image != nullptr);
        }
      };
      for (const ObjectInstance& o : s.objects) {
        for (const Primitive& p : o.parts) check(p);
      }
      ASSERT_EQ(s.background.size(), 2u);  // ground and backdrop
      for (const Primitive& p : s.background) check(p);
      // The backdrop faces the camera and stands behind every object.
      const Primitive& b = s.background[1];
      const Vec3 n = b.object_from_primitive.rotation * Vec3::UnitY();
      const Plane wall{b.object_from_primitive.translation, n};
      EXPECT_GT(wall.SignedDistance(CameraCenter(s)), 0.0);
      for (const ObjectInstance& o : s.objects) {
        for (const Vec3& c : CuboidKeypoints(o.dims))
          EXPECT_GT(wall.SignedDistance(o.world_from_object * c), 0.0);
      }
      if (s.environment.type == Environment::Type::kMap) {
        EXPECT_TRUE(s.environment.map != nullptr);
      }
    }
  }
}

// Video-like sequences: the scene is static within a sequence, the camera moves
// smoothly (bounded, jump-free steps), and every frame keeps the constraints.
TEST(Sampler, SequencesAreSmooth) {
  const SceneSpec spec =
      WithYaml("camera:\n  mode: sequence\n  sequence: {frames: 30, azimuth_span_deg: [90, 180]}\n");
  const Intrinsics k = spec.image.ToIntrinsics();
  for (long long seq = 0; seq < 3; ++seq) {
    std::vector<SceneInstance> frames;
    for (long long i = 0; i < 30; ++i) frames.push_back(SampleFrame(spec, 6, seq * 30 + i));
    std::vector<double> steps, turns;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const SceneInstance& s = frames[i];
      EXPECT_EQ(s.sequence_index, seq);
      EXPECT_EQ(SceneInstanceToJson(s).at("objects"), SceneInstanceToJson(frames[0]).at("objects"));
      EXPECT_EQ(SceneInstanceToJson(s).at("lights"), SceneInstanceToJson(frames[0]).at("lights"));
      const ObjectInstance& t = s.objects[0];
      const double frac = ProjectedHeightFraction(k, s.cam_from_world, t.world_from_object, t.dims);
      EXPECT_GE(frac, 0.2 - 1e-6);
      EXPECT_LE(frac, 0.6 + 1e-6);
      const double el = ViewpointDegrees(s.cam_from_world, t.world_from_object).y();
      EXPECT_GE(el, 10.0 - 1e-9);
      EXPECT_LE(el, 70.0 + 1e-9);
      if (i > 0) {
        const double dist = (CameraCenter(frames[i - 1]) - t.world_from_object.translation).norm();
        steps.push_back((CameraCenter(s) - CameraCenter(frames[i - 1])).norm() / dist);
        turns.push_back(RotationAngle(s.cam_from_world.rotation, frames[i - 1].cam_from_world.rotation) *
                        180.0 / kPi);
      }
    }
    // Per frame the azimuth advances by span / 29 <= 6.2 degrees and the elevation
    // by at most 2 pi 10 / 29 = 2.2 degrees; with the slow distance and jitter
    // swings, a step stays below 12 degrees of turn and 0.2 radians of arc.
    std::vector<double> sorted = steps;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (std::size_t i = 0; i < steps.size(); ++i) {
      EXPECT_LT(turns[i], 12.0) << "step " << i;
      EXPECT_LT(steps[i], 0.2) << "step " << i;
      EXPECT_LT(steps[i], 3.0 * median) << "step " << i << ": a jump";
      EXPECT_GT(steps[i], 0.0);
    }
  }
  // A different sequence is a different scene.
  EXPECT_NE(SceneInstanceToJson(SampleFrame(spec, 6, 0)).at("objects"),
            SceneInstanceToJson(SampleFrame(spec, 6, 30)).at("objects"));
}

TEST(Sampler, RenderSettingsFollowTheScene) {
  const SceneSpec spec = WithYaml(
      "render: {samples_per_pixel: 16, noise_sigma: [0.01, 0.02], blur_sigma: 0.5, "
      "normals: true, shadows: false}\n");
  for (long long f = 0; f < 5; ++f) {
    const RenderSettings r = SampleFrame(spec, 0, f).settings;
    EXPECT_EQ(r.samples_per_pixel, 16);
    EXPECT_GE(r.noise_sigma, 0.01);
    EXPECT_LE(r.noise_sigma, 0.02);
    EXPECT_EQ(r.blur_sigma, 0.5);
    EXPECT_TRUE(r.write_normals);
    EXPECT_FALSE(r.shadows);
  }
}

TEST(Sampler, ViewpointConvention) {
  // A camera at +x of the box sees azimuth 0; at +z, 90; above, elevation 90.
  const Rigid3 box;
  auto cam_at = [](const Vec3& c) {
    return Rigid3(LookRotation(-c, c.y() > 0.99 ? Vec3::UnitZ() : Vec3::UnitY()), c).Inverse();
  };
  EXPECT_TRUE(cpsim::testing::VecNear(ViewpointDegrees(cam_at(Vec3(2, 0, 0)), box), Vec2(0, 0), 1e-12));
  EXPECT_TRUE(cpsim::testing::VecNear(ViewpointDegrees(cam_at(Vec3(0, 0, 2)), box), Vec2(90, 0), 1e-12));
  EXPECT_NEAR(ViewpointDegrees(cam_at(Vec3(1, 1, 0)), box).y(), 45.0, 1e-12);
}

// targets.in_view (default true): every placed target has its projected centre
// and at least 5 corners inside the image, recomputed here from the cuboid.
TEST(Sampler, InViewKeepsEveryTargetDetectable) {
  int targets = 0, rejected_somewhere = 0;
  for (const std::string& name : CategoryNames()) {
    SCOPED_TRACE(name);
    SceneSpec spec = BuiltinScene(name);
    spec.targets.count = IntRange{3, 4};
    SceneSpec off = spec;
    off.targets.in_view = false;
    for (long long f = 0; f < 10; ++f) {
      const SampledFrame sf = SampleFrameWithReport(spec, 5, f);
      const SampledFrame so = SampleFrameWithReport(off, 5, f);
      if (so.report.targets_placed > sf.report.targets_placed) ++rejected_somewhere;
      const Intrinsics& k = sf.scene.intrinsics;
      for (const ObjectInstance& o : sf.scene.objects) {
        if (!o.is_target) continue;
        ++targets;
        int inside = 0;
        const Keypoints3 kps = CuboidKeypoints(o.dims);
        for (int i = 0; i < kNumKeypoints; ++i) {
          const Vec3 p = sf.scene.cam_from_world * (o.world_from_object * kps[i]);
          ASSERT_GT(p.z(), 0.0);
          const bool in = k.Contains(k.Project(p));
          if (i == 0)
            EXPECT_TRUE(in) << "centre outside, frame " << f;
          else if (in)
            ++inside;
        }
        EXPECT_GE(inside, 5) << "frame " << f << " id " << o.instance_id;
      }
    }
  }
  EXPECT_GT(targets, 120);           // 10 categories x 10 frames, at least the primary each
  EXPECT_GT(rejected_somewhere, 0);  // the option does something on these specs
}

}  // namespace
}  // namespace cpsim::sim
