// Exact bounds, surface distances and box overlap (sim/scene/geometry.h).
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "pipeline/core/random.h"
#include "sim/scene/geometry.h"
#include "tests/scene/surface_samples.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {
namespace {

using cpsim::testing::VecNear;
using Q = Eigen::Quaterniond;
constexpr double kPi = std::numbers::pi;

Primitive Make(Primitive::Type type, const Rigid3& placement = Rigid3()) {
  Primitive p;
  p.type = type;
  p.object_from_primitive = placement;
  return p;
}

Q RandomRotation(Rng& rng) {
  // Uniform on SO(3) (Shoemake's method).
  const double u1 = rng.Uniform(), u2 = rng.Uniform(), u3 = rng.Uniform();
  return Q(std::sqrt(u1) * std::cos(2 * kPi * u3), std::sqrt(1 - u1) * std::sin(2 * kPi * u2),
           std::sqrt(1 - u1) * std::cos(2 * kPi * u2), std::sqrt(u1) * std::sin(2 * kPi * u3));
}

std::shared_ptr<TriangleMesh> UnitCubeMesh() {
  auto m = std::make_shared<TriangleMesh>();
  for (int i = 0; i < 8; ++i)
    m->positions.emplace_back((i & 1) ? 0.5f : -0.5f, (i & 2) ? 0.5f : -0.5f, (i & 4) ? 0.5f : -0.5f);
  const int faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& f : faces) {
    m->triangles.push_back({static_cast<std::uint32_t>(f[0]), static_cast<std::uint32_t>(f[1]),
                            static_cast<std::uint32_t>(f[2])});
    m->triangles.push_back({static_cast<std::uint32_t>(f[0]), static_cast<std::uint32_t>(f[2]),
                            static_cast<std::uint32_t>(f[3])});
  }
  return m;
}

// A primitive of each type with fixed sizes.
std::vector<Primitive> OneOfEach() {
  std::vector<Primitive> v;
  Primitive p = Make(Primitive::Type::kBox);
  p.half_extents = Vec3(0.3, 0.5, 0.2);
  v.push_back(p);
  p = Make(Primitive::Type::kCylinder);
  p.radius = 0.2;
  p.half_height = 0.4;
  v.push_back(p);
  p = Make(Primitive::Type::kFrustum);
  p.radius = 0.3;
  p.radius_top = 0.1;
  p.half_height = 0.25;
  v.push_back(p);
  p = Make(Primitive::Type::kFrustum);  // a cone
  p.radius = 0.1;
  p.radius_top = 0.0;
  p.half_height = 0.35;
  v.push_back(p);
  p = Make(Primitive::Type::kSphere);
  p.radius = 0.27;
  v.push_back(p);
  p = Make(Primitive::Type::kTorus);
  p.radius = 0.3;
  p.minor_radius = 0.06;
  v.push_back(p);
  p = Make(Primitive::Type::kCapsule);
  p.radius = 0.08;
  p.half_height = 0.3;
  v.push_back(p);
  p = Make(Primitive::Type::kQuad);
  p.half_extents = Vec3(0.4, 0.0, 0.15);
  v.push_back(p);
  p = Make(Primitive::Type::kMesh);
  p.mesh = UnitCubeMesh();
  p.mesh_scale = Vec3(0.2, 0.5, 0.3);
  v.push_back(p);
  return v;
}

// ---------------------------------------------------------------- bounds

TEST(PrimitiveBounds, AnalyticCases) {
  // Box rotated 45 degrees about y: x and z extents are (h_x + h_z) / sqrt(2).
  Primitive box = Make(Primitive::Type::kBox, Rigid3(AxisAngle(Vec3::UnitY(), kPi / 4), Vec3(1, 2, 3)));
  box.half_extents = Vec3(1.0, 0.5, 0.2);
  Aabb b = PrimitiveBounds(box);
  const double e = 1.2 / std::sqrt(2.0);
  EXPECT_TRUE(VecNear(b.min, Vec3(1 - e, 1.5, 3 - e), 1e-12));
  EXPECT_TRUE(VecNear(b.max, Vec3(1 + e, 2.5, 3 + e), 1e-12));

  // Cylinder tilted by alpha about z: axis (-sin a, cos a, 0); x extent hh sin a + r cos a.
  const double a = 0.3, r = 0.2, hh = 0.7;
  Primitive cyl = Make(Primitive::Type::kCylinder, Rigid3(AxisAngle(Vec3::UnitZ(), a), Vec3::Zero()));
  cyl.radius = r;
  cyl.half_height = hh;
  b = PrimitiveBounds(cyl);
  EXPECT_TRUE(
      VecNear(b.max, Vec3(hh * std::sin(a) + r * std::cos(a), hh * std::cos(a) + r * std::sin(a), r), 1e-12));
  EXPECT_TRUE(VecNear(b.min, -b.max, 1e-12));

  // Torus standing in the xy plane (axis z): R + r along x and y, r along z.
  Primitive torus = Make(Primitive::Type::kTorus, Rigid3(RotationFromYTo(Vec3::UnitZ()), Vec3::Zero()));
  torus.radius = 2.0;
  torus.minor_radius = 0.5;
  b = PrimitiveBounds(torus);
  EXPECT_TRUE(VecNear(b.max, Vec3(2.5, 2.5, 0.5), 1e-12));

  // Capsule along x.
  Primitive cap = Make(Primitive::Type::kCapsule, Rigid3(RotationFromYTo(Vec3::UnitX()), Vec3::Zero()));
  cap.radius = 0.1;
  cap.half_height = 1.0;
  b = PrimitiveBounds(cap);
  EXPECT_TRUE(VecNear(b.max, Vec3(1.1, 0.1, 0.1), 1e-12));

  // Upright frustum: wider disk sets the horizontal extent.
  Primitive fr = Make(Primitive::Type::kFrustum);
  fr.radius = 1.0;
  fr.radius_top = 0.5;
  fr.half_height = 2.0;
  b = PrimitiveBounds(fr);
  EXPECT_TRUE(VecNear(b.min, Vec3(-1, -2, -1), 1e-12));
  EXPECT_TRUE(VecNear(b.max, Vec3(1, 2, 1), 1e-12));
  // Frustum lying along -x (rotation about z by 90 degrees): the bottom disk at +x.
  fr.object_from_primitive = Rigid3(AxisAngle(Vec3::UnitZ(), kPi / 2), Vec3::Zero());
  b = PrimitiveBounds(fr);
  EXPECT_TRUE(VecNear(b.min, Vec3(-2, -1, -1), 1e-12));
  EXPECT_TRUE(VecNear(b.max, Vec3(2, 1, 1), 1e-12));
}

// The closed forms against dense parametric surface samples, for every type in
// random orientations: no sample outside the bounds, and the extreme samples
// reach every face of the bounds to within the sampling resolution.
TEST(PrimitiveBounds, MatchSurfaceSamplesInRandomPoses) {
  Rng rng(SeedFor(7, "bounds-test"));
  for (int trial = 0; trial < 8; ++trial) {
    for (Primitive p : OneOfEach()) {
      p.object_from_primitive =
          Rigid3(RandomRotation(rng), Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)));
      const Aabb exact = PrimitiveBounds(p);
      Aabb sampled;
      for (const Vec3& x : testing::SurfaceSamples(p, 160)) sampled.Extend(x);
      const double size = exact.Size().maxCoeff();
      SCOPED_TRACE("type " + std::to_string(static_cast<int>(p.type)) + " trial " + std::to_string(trial));
      EXPECT_TRUE(((sampled.min - exact.min).array() >= -1e-12).all())
          << sampled.ToString() << " vs " << exact.ToString();
      EXPECT_TRUE(((exact.max - sampled.max).array() >= -1e-12).all())
          << sampled.ToString() << " vs " << exact.ToString();
      // Sampling step 2 pi / 160: a curved extreme is missed by at most r (1 - cos(pi / 160)) ~ 2e-4 r.
      EXPECT_TRUE(VecNear(sampled.min, exact.min, 1e-3 * size));
      EXPECT_TRUE(VecNear(sampled.max, exact.max, 1e-3 * size));
    }
  }
}

TEST(PrimitiveBounds, MeshWithoutMeshIsEmpty) {
  EXPECT_TRUE(PrimitiveBounds(Make(Primitive::Type::kMesh)).Empty());
  EXPECT_TRUE(Aabb().Empty());
}

// ---------------------------------------------------------------- surface distance

struct DistanceCase {
  Vec3 p;
  double expected;
};

void ExpectDistances(const Primitive& prim, const std::vector<DistanceCase>& cases) {
  for (const DistanceCase& c : cases) {
    EXPECT_NEAR(PrimitiveSurfaceDistance(prim, c.p), c.expected, 1e-12) << "at [" << c.p.transpose() << "]";
  }
}

TEST(SurfaceDistance, Sphere) {
  Primitive s = Make(Primitive::Type::kSphere);
  s.radius = 0.5;
  ExpectDistances(
      s, {{Vec3(0, 0, 0), 0.5}, {Vec3(1, 0, 0), 0.5}, {Vec3(0.3, 0.4, 0), 0.0}, {Vec3(0, 0, -2), 1.5}});
}

TEST(SurfaceDistance, Box) {
  Primitive b = Make(Primitive::Type::kBox);
  b.half_extents = Vec3(1, 2, 3);
  ExpectDistances(b, {{Vec3(0, 0, 0), 1.0},             // centre: nearest face x
                      {Vec3(2, 0, 0), 1.0},             // outside a face
                      {Vec3(2, 3, 0), std::sqrt(2.0)},  // outside an edge
                      {Vec3(2, 3, 4), std::sqrt(3.0)},  // outside a corner
                      {Vec3(0.5, 1.9, 0), 0.1},         // inside, near the +y face
                      {Vec3(1, 0, 0), 0.0}});           // on a face
}

TEST(SurfaceDistance, CappedCylinder) {
  Primitive c = Make(Primitive::Type::kCylinder);
  c.radius = 1.0;
  c.half_height = 2.0;
  ExpectDistances(c, {{Vec3(0, 0, 0), 1.0},             // axis: the side is nearer than the caps
                      {Vec3(0, 3, 0), 1.0},             // above the top cap
                      {Vec3(0, 1.9, 0), 0.1},           // inside, under the cap
                      {Vec3(3, 0, 0), 2.0},             // beside the side
                      {Vec3(0, 0, -1.5), 0.5},          // beside, along z
                      {Vec3(2, 3, 0), std::sqrt(2.0)},  // outside the rim
                      {Vec3(0.6, 0.0, 0.8), 0.0}});     // on the side
}

TEST(SurfaceDistance, FrustumAndCone) {
  // Cone: base radius 1 at y = -1, apex at y = 1. Side line (1,-1)-(0,1), unit
  // outward normal (2, 1)/sqrt(5).
  Primitive c = Make(Primitive::Type::kFrustum);
  c.radius = 1.0;
  c.radius_top = 0.0;
  c.half_height = 1.0;
  ExpectDistances(c, {{Vec3(0, 0, 0), 1.0 / std::sqrt(5.0)},  // on the axis: to the side
                      {Vec3(0, 2, 0), 1.0},                   // above the apex
                      {Vec3(2, -1, 0), 1.0},                  // beyond the base rim
                      {Vec3(0, -3, 0), 2.0},                  // below the base
                      {Vec3(0.5, 0, 0), 0.0},                 // on the side
                      {Vec3(0, -0.9, 0), 0.1}});              // inside above the base
  // Frustum radii 1 (bottom) and 0.5 (top), hh 1: a point level with the top rim, outside it.
  Primitive f = c;
  f.radius_top = 0.5;
  const Vec2 n = Vec2(2.0, 0.5).normalized();  // outward normal of the side line (1,-1)-(0.5,1)
  // Point (1, 0) in the (rho, y) plane: distance to the side line through (1, -1).
  const double d_side = std::abs((Vec2(1, 0) - Vec2(1, -1)).dot(n));
  ExpectDistances(f, {{Vec3(1, 0, 0), d_side}, {Vec3(0, 1.5, 0), 0.5}, {Vec3(0.25, 1, 0), 0.0}});
}

TEST(SurfaceDistance, Capsule) {
  Primitive c = Make(Primitive::Type::kCapsule);
  c.radius = 0.5;
  c.half_height = 1.0;
  ExpectDistances(c, {{Vec3(0, 0, 0), 0.5},
                      {Vec3(0, 2, 0), 0.5},
                      {Vec3(1, 0, 0), 0.5},
                      {Vec3(0, 1.5, 0), 0.0},
                      {Vec3(1, 2, 0), std::sqrt(2.0) - 0.5}});
}

TEST(SurfaceDistance, Torus) {
  Primitive t = Make(Primitive::Type::kTorus);
  t.radius = 2.0;
  t.minor_radius = 0.5;
  ExpectDistances(t, {{Vec3(0, 0, 0), 1.5},                   // centre of the hole
                      {Vec3(2, 0, 0), 0.5},                   // tube centre
                      {Vec3(0, 0, 2.5), 0.0},                 // on the outer equator
                      {Vec3(0, 1, 0), std::sqrt(5.0) - 0.5},  // above the centre
                      {Vec3(3, 0, 0), 0.5},                   // outside
                      {Vec3(0, 0.5, -2), 0.0}});              // on the top
}

TEST(SurfaceDistance, Quad) {
  Primitive q = Make(Primitive::Type::kQuad);
  q.half_extents = Vec3(1, 0, 2);
  ExpectDistances(q, {{Vec3(0, 0.3, 0), 0.3},
                      {Vec3(0, -0.3, 0), 0.3},
                      {Vec3(2, 0, 0), 1.0},
                      {Vec3(2, 1, 3), std::sqrt(3.0)},
                      {Vec3(0.5, 0, 0.5), 0.0}});
}

// A cube mesh scaled per axis against the analytic box (independent code paths),
// placed by a rigid transform.
TEST(SurfaceDistance, MeshMatchesBoxAtRandomPoints) {
  Rng rng(SeedFor(11, "mesh-box"));
  const Rigid3 pose(RandomRotation(rng), Vec3(0.3, -0.2, 0.1));
  Primitive mesh = Make(Primitive::Type::kMesh, pose);
  mesh.mesh = UnitCubeMesh();
  mesh.mesh_scale = Vec3(2, 4, 6);
  Primitive box = Make(Primitive::Type::kBox, pose);
  box.half_extents = Vec3(1, 2, 3);
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
    EXPECT_NEAR(PrimitiveSurfaceDistance(mesh, p), PrimitiveSurfaceDistance(box, p), 1e-6) << p.transpose();
  }
  EXPECT_TRUE(VecNear(PrimitiveBounds(mesh).min, PrimitiveBounds(box).min, 1e-6));
  EXPECT_TRUE(VecNear(PrimitiveBounds(mesh).max, PrimitiveBounds(box).max, 1e-6));
}

// Placement: the distance of a placed primitive at T p equals the canonical one at p;
// every parametric surface sample is at distance ~0.
TEST(SurfaceDistance, InvariantUnderPlacementAndZeroOnSurfaceSamples) {
  Rng rng(SeedFor(5, "placement"));
  for (Primitive p : OneOfEach()) {
    const Primitive canonical = p;
    p.object_from_primitive =
        Rigid3(RandomRotation(rng), Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)));
    for (int i = 0; i < 20; ++i) {
      const Vec3 x(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      EXPECT_NEAR(PrimitiveSurfaceDistance(p, p.object_from_primitive * x),
                  PrimitiveSurfaceDistance(canonical, x), 1e-12);
    }
    double worst = 0.0;
    for (const Vec3& x : testing::SurfaceSamples(p, 24))
      worst = std::max(worst, PrimitiveSurfaceDistance(p, x));
    EXPECT_LT(worst, 1e-9) << "type " << static_cast<int>(p.type);
  }
}

TEST(SurfaceDistance, ObjectIsMinimumOverParts) {
  ObjectInstance o;
  Primitive a = Make(Primitive::Type::kSphere, Rigid3(Q::Identity(), Vec3(-1, 0, 0)));
  a.radius = 0.5;
  Primitive b = Make(Primitive::Type::kSphere, Rigid3(Q::Identity(), Vec3(2, 0, 0)));
  b.radius = 0.25;
  o.parts = {a, b};
  EXPECT_NEAR(SurfaceDistance(o, Vec3(0, 0, 0)), 0.5, 1e-12);
  EXPECT_NEAR(SurfaceDistance(o, Vec3(1.5, 0, 0)), 0.25, 1e-12);
  EXPECT_TRUE(InsideSolidPart(o, Vec3(-1.2, 0, 0)));
  EXPECT_FALSE(InsideSolidPart(o, Vec3(0.5, 0, 0)));
  EXPECT_TRUE(std::isinf(SurfaceDistance(ObjectInstance{}, Vec3::Zero())));
}

// ---------------------------------------------------------------- boxes

TEST(OrientedBoxesOverlap, AxisAlignedAndRotatedCases) {
  const Vec3 unit = Vec3::Ones();
  auto at = [](double x, double yaw = 0.0) { return Rigid3(AxisAngle(Vec3::UnitY(), yaw), Vec3(x, 0, 0)); };
  EXPECT_TRUE(OrientedBoxesOverlap(at(0), unit, at(0.99), unit));
  EXPECT_FALSE(OrientedBoxesOverlap(at(0), unit, at(1.0), unit));  // touching faces
  EXPECT_FALSE(OrientedBoxesOverlap(at(0), unit, at(1.01), unit));
  EXPECT_TRUE(OrientedBoxesOverlap(at(0), unit, at(1.01), unit, 0.01));  // margin grows both
  // A cube turned 45 degrees about y reaches sqrt(2)/2 along x.
  const double reach = 0.5 + std::sqrt(0.5);
  EXPECT_TRUE(OrientedBoxesOverlap(at(0), unit, at(reach - 1e-6, kPi / 4), unit));
  EXPECT_FALSE(OrientedBoxesOverlap(at(0), unit, at(reach + 1e-6, kPi / 4), unit));
}

// The separating-axis test against a brute-force point test (grid of points of A
// inside B): a point of A found inside B implies overlap; overlap implies a grid
// point of A within the grid spacing of B.
TEST(OrientedBoxesOverlap, AgreesWithPointSampling) {
  Rng rng(SeedFor(3, "sat"));
  int overlaps = 0, separated = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3 da(rng.Uniform(0.2, 1), rng.Uniform(0.2, 1), rng.Uniform(0.2, 1));
    const Vec3 db(rng.Uniform(0.2, 1), rng.Uniform(0.2, 1), rng.Uniform(0.2, 1));
    const Rigid3 a(RandomRotation(rng), Vec3::Zero());
    const Rigid3 b(RandomRotation(rng),
                   Vec3(rng.Uniform(-1.2, 1.2), rng.Uniform(-1.2, 1.2), rng.Uniform(-1.2, 1.2)));
    constexpr int kN = 24;
    const double spacing = da.maxCoeff() / kN;
    bool found = false, found_grown = false;
    for (int i = 0; i <= kN; ++i) {
      for (int j = 0; j <= kN; ++j) {
        for (int k = 0; k <= kN; ++k) {
          const Vec3 local = (Vec3(i, j, k) / kN - Vec3::Constant(0.5)).cwiseProduct(da);
          const Vec3 w = a * local;
          found = found || PointInBox(b, db, w, 0.0);
          found_grown = found_grown || PointInBox(b, db, w, spacing);
        }
      }
    }
    const bool sat = OrientedBoxesOverlap(a, da, b, db);
    if (found) {
      EXPECT_TRUE(sat) << "trial " << trial;
    }
    if (sat) {
      EXPECT_TRUE(found_grown) << "trial " << trial;
    }
    (sat ? overlaps : separated)++;
  }
  // Both outcomes occur often enough for the test to mean something.
  EXPECT_GT(overlaps, 50);
  EXPECT_GT(separated, 50);
}

TEST(Placement, SegmentPlacementAndScaling) {
  const Rigid3 t = SegmentPlacement(Vec3(0, 0, 0), Vec3(0, 0, 2));
  EXPECT_TRUE(VecNear(t * Vec3(0, 1, 0), Vec3(0, 0, 2), 1e-12));
  EXPECT_TRUE(VecNear(t * Vec3(0, -1, 0), Vec3(0, 0, 0), 1e-12));
  EXPECT_TRUE(VecNear(RotationFromYTo(-Vec3::UnitY()) * Vec3::UnitY(), -Vec3::UnitY(), 1e-12));
  std::vector<Primitive> parts = OneOfEach();
  for (Primitive& p : parts) p.object_from_primitive.translation = Vec3(0.1, 0.2, 0.3);
  const Aabb before = PartsBounds(parts);
  ScaleParts(2.5, &parts);
  const Aabb after = PartsBounds(parts);
  EXPECT_TRUE(VecNear(after.min, 2.5 * before.min, 1e-9));
  EXPECT_TRUE(VecNear(after.max, 2.5 * before.max, 1e-9));
}

}  // namespace
}  // namespace cpsim::sim
