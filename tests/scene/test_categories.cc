// Category models (sim/scene/categories.h): exact cuboids, the laptop's closed
// form, relative dims against docs/reference.md#relative-dims, symmetry and attributes.
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "pipeline/core/cuboid.h"
#include "sim/scene/categories.h"
#include "sim/scene/geometry.h"
#include "sim/scene/scene_spec.h"
#include "tests/scene/surface_samples.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {
namespace {

using cpsim::testing::VecNear;
constexpr double kDeg = std::numbers::pi / 180.0;

ObjectInstance Build(const std::string& category, const ShapeValues& values) {
  static const std::shared_ptr<const MeshAsset> shoe = DefaultScene("shoe").assets.mesh;
  BuildResult r = BuildCategoryObject(category, values, category == "shoe" ? shoe : nullptr);
  EXPECT_TRUE(r.ok()) << r.ToString();
  return r.object;
}

ShapeValues Sample(const std::string& category, std::uint64_t i, const ShapeRanges& ranges = {}) {
  Rng rng(SeedFor(2024, "category-test", {HashString(category), i}));
  return SampleShape(GetCategory(category), ranges, rng);
}

TEST(Categories, TableIsComplete) {
  const std::vector<std::string> expected = {"bike",  "book", "bottle", "camera", "cereal_box",
                                             "chair", "cup",  "mug",    "laptop", "shoe"};
  EXPECT_EQ(CategoryNames(), expected);
  for (const std::string& name : expected) {
    const CategoryInfo& c = GetCategory(name);
    EXPECT_FALSE(c.params.empty());
    EXPECT_FALSE(c.material_slots.empty());
    for (const ShapeParamInfo& p : c.params) {
      EXPECT_LE(p.min, p.default_range.lo) << name << "." << p.name;
      EXPECT_LE(p.default_range.lo, p.default_range.hi) << name << "." << p.name;
      EXPECT_LE(p.default_range.hi, p.max) << name << "." << p.name;
      EXPECT_FALSE(p.doc.empty());
    }
  }
  EXPECT_EQ(FindCategory("sofa"), nullptr);
}

// The cuboid is the union of the parts' exact bounds, centred at the origin; and,
// independently, dense samples of every part's surface stay inside the cuboid and
// reach each of its six faces.
TEST(Categories, ExactCuboidForEveryCategory) {
  for (const std::string& name : CategoryNames()) {
    for (std::uint64_t i = 0; i < 6; ++i) {
      SCOPED_TRACE(name + " sample " + std::to_string(i));
      const ObjectInstance o = Build(name, Sample(name, i));
      ASSERT_FALSE(o.parts.empty());
      const Aabb bounds = PartsBounds(o.parts);
      EXPECT_TRUE(VecNear(bounds.Center(), Vec3::Zero(), 1e-12));
      EXPECT_TRUE(VecNear(bounds.Size(), o.dims, 1e-12));
      EXPECT_TRUE(o.dims.allFinite() && o.dims.minCoeff() > 0.0);
      Aabb sampled;
      for (const Primitive& p : o.parts) {
        for (const Vec3& x : testing::SurfaceSamples(p, 96)) sampled.Extend(x);
      }
      EXPECT_TRUE(((sampled.min + 0.5 * o.dims).array() >= -1e-9).all()) << sampled.ToString();
      EXPECT_TRUE(((0.5 * o.dims - sampled.max).array() >= -1e-9).all()) << sampled.ToString();
      // Step pi/48 on curves: extremes missed by at most r (1 - cos(pi/96)) < 1e-3 r.
      EXPECT_TRUE(VecNear(sampled.min, -0.5 * o.dims, 1e-3 * o.dims.maxCoeff()));
      EXPECT_TRUE(VecNear(sampled.max, 0.5 * o.dims, 1e-3 * o.dims.maxCoeff()));
    }
  }
}

// Closed form of the laptop cuboid (base w x tb x d on the ground, lid of length L
// and thickness tl hinged at the base's back top edge, opened by theta):
//   x = w,  y = tb + L sin(theta) + max(0, tl cos(theta)),
//   z = d + tl sin(theta) - min(0, L cos(theta)).
TEST(Categories, LaptopCuboidFollowsHingeClosedForm) {
  ShapeValues v = DefaultShape(GetCategory("laptop"));
  v["width"] = 0.34;
  v["depth"] = 0.24;
  v["base_thickness"] = 0.018;
  v["lid_thickness"] = 0.007;
  Vec3 previous = Vec3::Zero();
  for (double fraction : {1.0, 0.92}) {
    for (double theta_deg : {60.0, 75.0, 90.0, 105.0, 120.0, 130.0}) {
      v["lid_length_fraction"] = fraction;
      v["hinge_angle_deg"] = theta_deg;
      const ObjectInstance o = Build("laptop", v);
      const double t = theta_deg * kDeg, len = 0.24 * fraction, tl = 0.007;
      const Vec3 expected(0.34, 0.018 + len * std::sin(t) + std::max(0.0, tl * std::cos(t)),
                          0.24 + tl * std::sin(t) - std::min(0.0, len * std::cos(t)));
      EXPECT_TRUE(VecNear(o.dims, expected, 1e-12)) << "theta " << theta_deg << " fraction " << fraction;
      EXPECT_DOUBLE_EQ(o.attributes.at("hinge_angle_deg").get<double>(), theta_deg);
      EXPECT_FALSE(VecNear(o.dims, previous, 1e-3)) << "the cuboid must change with the angle";
      previous = o.dims;
    }
  }
}

struct RelStats {
  Vec2 lo = Vec2::Constant(1e300), hi = Vec2::Constant(-1e300);
  double best_joint = 1e300;  // min over samples of max(|r - e| / e) over x/y, z/y
};

RelStats RelativeDimsStats(const std::string& name, const ShapeRanges& ranges, const Vec3& example, int n) {
  RelStats s;
  for (int i = 0; i < n; ++i) {
    const Vec3 r = RelativeDims(Build(name, Sample(name, static_cast<std::uint64_t>(i), ranges)).dims);
    const Vec2 xz(r.x(), r.z());
    s.lo = s.lo.cwiseMin(xz);
    s.hi = s.hi.cwiseMax(xz);
    s.best_joint = std::min(s.best_joint, std::max(std::abs(r.x() - example.x()) / example.x(),
                                                   std::abs(r.z() - example.z()) / example.z()));
  }
  return s;
}

// With the ranges of each builtin scene, the sampled relative dims (x/y, 1, z/y)
// cover the published example of docs/reference.md#relative-dims on each axis, and some sample lies
// within 10% of it on both axes at once. (Bottle and cup are round, so x = z
// while the examples differ by 15% and 0%: 10% joint still holds.) Books are
// checked lying flat, as in the example; mugs have no published example.
TEST(Categories, RelativeDimsCoverPublishedExamples) {
  for (const std::string& name : CategoryNames()) {
    const CategoryInfo& c = GetCategory(name);
    ShapeRanges ranges = BuiltinScene(name).shape;
    if (!c.published_relative_dims) {
      EXPECT_EQ(name, "mug");
      const RelStats s = RelativeDimsStats(name, ranges, Vec3::Ones(), 3000);
      std::printf("%-10s x/y [%.3f, %.3f]  z/y [%.3f, %.3f]  (no published example)\n", name.c_str(),
                  s.lo.x(), s.hi.x(), s.lo.y(), s.hi.y());
      // The handle makes every mug wider (x) than deep (z).
      EXPECT_GT(s.lo.x(), s.lo.y());
      EXPECT_GT(s.hi.x(), s.hi.y());
      continue;
    }
    if (name == "book") ranges["standing"] = Range{0.0, 0.0};
    const Vec3 ex = *c.published_relative_dims;
    const RelStats s = RelativeDimsStats(name, ranges, ex, 3000);
    std::printf("%-10s x/y [%.3f, %.3f] (example %.2f)  z/y [%.3f, %.3f] (example %.2f)  nearest %.1f%%\n",
                name.c_str(), s.lo.x(), s.hi.x(), ex.x(), s.lo.y(), s.hi.y(), ex.z(), 100 * s.best_joint);
    EXPECT_LE(s.lo.x(), ex.x()) << name;
    EXPECT_GE(s.hi.x(), ex.x()) << name;
    EXPECT_LE(s.lo.y(), ex.z()) << name;
    EXPECT_GE(s.hi.y(), ex.z()) << name;
    EXPECT_LT(s.best_joint, 0.10) << name;
  }
}

TEST(Categories, SymmetryFlags) {
  for (const std::string& name : CategoryNames()) {
    const ObjectInstance o = Build(name, DefaultShape(GetCategory(name)));
    SCOPED_TRACE(name);
    if (name == "bottle" || name == "cup") {
      EXPECT_EQ(o.symmetry.type, Symmetry::Type::kContinuousY);
      EXPECT_EQ(o.symmetry.training_rotations, 12);
    } else if (name == "chair") {
      EXPECT_EQ(o.symmetry.type, Symmetry::Type::kNone);
      EXPECT_EQ(o.symmetry.training_rotations, 4);
    } else {
      EXPECT_EQ(o.symmetry.type, Symmetry::Type::kNone);
      EXPECT_EQ(o.symmetry.training_rotations, 1);
    }
    ASSERT_TRUE(o.attributes.contains("shape"));
    EXPECT_EQ(o.attributes.at("shape").size(), GetCategory(name).params.size());
  }
}

TEST(Categories, AttributesAndPoses) {
  EXPECT_EQ(Build("mug", DefaultShape(GetCategory("mug"))).attributes.at("mug"), true);
  EXPECT_EQ(Build("cup", DefaultShape(GetCategory("cup"))).attributes.at("mug"), false);
  EXPECT_EQ(Build("chair", DefaultShape(GetCategory("chair"))).attributes.at("symmetric"), false);

  ShapeValues book = DefaultShape(GetCategory("book"));
  book["page_height"] = 0.25;
  book["page_width"] = 0.17;
  book["thickness"] = 0.03;
  book["standing"] = 0.0;
  const ObjectInstance flat = Build("book", book);
  EXPECT_EQ(flat.attributes.at("pose"), "flat");
  EXPECT_TRUE(VecNear(flat.dims, Vec3(0.25, 0.03, 0.17), 1e-12));
  book["standing"] = 1.0;
  const ObjectInstance standing = Build("book", book);
  EXPECT_EQ(standing.attributes.at("pose"), "standing");
  EXPECT_TRUE(VecNear(standing.dims, Vec3(0.03, 0.25, 0.17), 1e-12));

  // The mug's handle sticks out on +x: wider than deep, and the body axis sits on the -x side.
  ShapeValues mug = DefaultShape(GetCategory("mug"));
  const ObjectInstance m = Build("mug", mug);
  EXPECT_GT(m.dims.x(), m.dims.z() + 0.01);
  EXPECT_NEAR(m.dims.z(), 2.0 * mug["body_radius"], 1e-12);
  EXPECT_LT(m.parts[0].object_from_primitive.translation.x(), -0.005);

  // The cereal box is exactly its three parameters.
  ShapeValues box = DefaultShape(GetCategory("cereal_box"));
  EXPECT_TRUE(VecNear(Build("cereal_box", box).dims, Vec3(box["width"], box["height"], box["depth"]), 1e-15));
}

// What the dataset writer's "supported" corner flag sees: every corner of a
// cereal box or a book lies on the surface; a bottle's corners lie off it, the
// bottom ones at r (sqrt 2 - 1) from the base rim (the nearest surface point in
// the corner's meridian plane).
TEST(Categories, SurfaceDistanceAtCuboidCorners) {
  for (const char* name : {"cereal_box", "book"}) {
    for (std::uint64_t i = 0; i < 5; ++i) {
      const ObjectInstance o = Build(name, Sample(name, i));
      const Keypoints3 kps = CuboidKeypoints(o.dims);
      for (int k = 1; k < kNumKeypoints; ++k) {
        EXPECT_LT(SurfaceDistance(o, kps[static_cast<size_t>(k)]), 1e-12) << name << " corner " << k;
      }
    }
  }
  ShapeValues v = DefaultShape(GetCategory("bottle"));
  const ObjectInstance bottle = Build("bottle", v);
  const double r = v["body_radius"];
  const Keypoints3 kps = CuboidKeypoints(bottle.dims);
  for (int k : {1, 2, 5, 6}) {  // y < 0: the bottom corners
    EXPECT_NEAR(SurfaceDistance(bottle, kps[static_cast<size_t>(k)]), r * (std::sqrt(2.0) - 1.0), 1e-12);
  }
  for (int k : {3, 4, 7, 8}) EXPECT_GT(SurfaceDistance(bottle, kps[static_cast<size_t>(k)]), 1e-3);
}

TEST(Categories, ShoeIsTheScaledMesh) {
  const SceneSpec spec = DefaultScene("shoe");
  ASSERT_TRUE(spec.assets.mesh);
  std::vector<std::string> names;
  for (const auto& part : spec.assets.mesh->parts) names.push_back(part.name);
  EXPECT_EQ(names, (std::vector<std::string>{"sole", "heel", "upper", "toe"}));
  ShapeValues v = DefaultShape(GetCategory("shoe"));
  v["length"] = 0.3;
  v["width_ratio"] = 0.37;
  v["height_ratio"] = 0.4;
  const ObjectInstance o = Build("shoe", v);
  EXPECT_TRUE(VecNear(o.dims, Vec3(0.111, 0.12, 0.3), 1e-9));
  EXPECT_EQ(o.parts.size(), 4u);
  EXPECT_EQ(o.attributes.at("mesh"), "builtin:shoe.obj");
}

TEST(Categories, BuildFailuresAreResults) {
  ShapeValues v = DefaultShape(GetCategory("laptop"));
  v.erase("hinge_angle_deg");
  BuildResult r = BuildCategoryObject("laptop", v);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status, BuildStatus::kMissingParameter);
  EXPECT_EQ(r.message, "shape parameter 'hinge_angle_deg' of 'laptop' is missing or not finite");
  EXPECT_EQ(r.ToString(),
            "BuildResult(status=missing_parameter, message='shape parameter 'hinge_angle_deg' of 'laptop' is "
            "missing or not finite')");
  v["hinge_angle_deg"] = std::nan("");
  EXPECT_EQ(BuildCategoryObject("laptop", v).status, BuildStatus::kMissingParameter);

  r = BuildCategoryObject("shoe", DefaultShape(GetCategory("shoe")), nullptr);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status, BuildStatus::kMissingMesh);
  EXPECT_EQ(r.message, "the shoe model needs a mesh asset with at least one part");

  // A mesh flat along z.
  auto triangle = std::make_shared<TriangleMesh>();
  triangle->positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  triangle->triangles = {{0, 1, 2}};
  auto flat = std::make_shared<MeshAsset>();
  flat->name = "flat.obj";
  flat->parts.push_back({"upper", triangle});
  r = BuildCategoryObject("shoe", DefaultShape(GetCategory("shoe")), flat);
  EXPECT_EQ(r.status, BuildStatus::kDegenerateMesh);
  EXPECT_EQ(r.ToString(),
            "BuildResult(status=degenerate_mesh, message='the shoe mesh 'flat.obj' has zero extent along an "
            "axis')");

  ShapeValues box = DefaultShape(GetCategory("cereal_box"));
  box["width"] = 0.0;
  r = BuildCategoryObject("cereal_box", box);
  EXPECT_EQ(r.status, BuildStatus::kDegenerateCuboid);
  EXPECT_EQ(r.message, "the 'cereal_box' model produced a degenerate cuboid");

  r = BuildCategoryObject("sofa", {});
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status, BuildStatus::kUnknownCategory);
  EXPECT_EQ(r.ToString(), "BuildResult(status=unknown_category, message='unknown category 'sofa'')");

  const BuildResult none;
  EXPECT_FALSE(none.ok());
  EXPECT_EQ(none.ToString(), "BuildResult(status=not_run, message='not run')");
}

TEST(Categories, BuildResultToStringNamesTheModel) {
  ShapeValues box = DefaultShape(GetCategory("cereal_box"));
  box["width"] = 0.2;
  box["height"] = 0.3;
  box["depth"] = 0.05;
  const BuildResult r = BuildCategoryObject("cereal_box", box);
  ASSERT_TRUE(r.ok()) << r.ToString();
  EXPECT_EQ(r.status, BuildStatus::kOk);
  EXPECT_EQ(r.message, "ok");
  EXPECT_EQ(r.ToString(),
            "BuildResult(status=ok, category=cereal_box, parts=1, dims=[0.2, 0.3, 0.05], message='ok')");
  EXPECT_EQ(BuildStatusName(BuildStatus::kDegenerateCuboid), "degenerate_cuboid");
  EXPECT_EQ(BuildStatusName(BuildStatus::kMissingMesh), "missing_mesh");
}

TEST(Categories, SampleShapeStaysInRangesAndIsDeterministic) {
  const CategoryInfo& c = GetCategory("chair");
  ShapeRanges ranges;
  ranges["seat_height"] = Range{0.45, 0.46};
  for (std::uint64_t i = 0; i < 50; ++i) {
    const ShapeValues a = Sample("chair", i, ranges), b = Sample("chair", i, ranges);
    EXPECT_EQ(a, b);
    for (const ShapeParamInfo& p : c.params) {
      const Range r = ranges.count(p.name) ? ranges.at(p.name) : p.default_range;
      EXPECT_TRUE(r.Contains(a.at(p.name))) << p.name;
    }
  }
  // Probability parameters give 0/1 with the stated frequency (binomial, n = 4000,
  // p = 0.3: sd 0.0072; 5 sd tolerance).
  int standing = 0;
  for (std::uint64_t i = 0; i < 4000; ++i) standing += Sample("book", i).at("standing") > 0.5 ? 1 : 0;
  EXPECT_NEAR(standing / 4000.0, 0.3, 0.036);
}

// Hard-limit corners of every parameter box still give valid, finite objects.
TEST(Categories, ExtremeParametersStayValid) {
  for (const std::string& name : CategoryNames()) {
    const CategoryInfo& c = GetCategory(name);
    for (int corner = 0; corner < 4; ++corner) {
      ShapeValues v;
      int k = 0;
      for (const ShapeParamInfo& p : c.params) {
        const bool high = ((corner + k++) % 2) == 1;
        v[p.name] =
            p.kind == ShapeParamInfo::Kind::kProbability ? (high ? 1.0 : 0.0) : (high ? p.max : p.min);
      }
      const ObjectInstance o = Build(name, v);
      EXPECT_TRUE(o.dims.allFinite() && o.dims.minCoeff() > 0.0) << name << " corner " << corner;
      for (const Primitive& p : o.parts) {
        EXPECT_TRUE(p.object_from_primitive.IsFinite());
        EXPECT_GE(p.radius, 0.0);
        EXPECT_GE(p.minor_radius, 0.0);
        EXPECT_GE(p.half_height, 0.0);
      }
    }
  }
}

}  // namespace
}  // namespace cpsim::sim
