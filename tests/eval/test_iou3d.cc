// 3D IoU (pipeline/eval/iou3d.h): docs/reference.md#iou3d reference values, Objectron's own
// numbers (reference/iou_pairs.json), an independent Monte-Carlo estimate, the
// Qhull path as a second implementation, and degenerate inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pipeline/core/error.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/random.h"
#include "pipeline/eval/iou3d.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

Box3 MakeBox(const Vec3& dims, const Vec3& t = Vec3::Zero(),
             const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  Box3 b;
  b.dims = dims;
  b.target_from_box = Rigid3(q, t);
  return b;
}

Box3 UnitCube(const Vec3& t = Vec3::Zero()) { return MakeBox(Vec3::Ones(), t); }

Eigen::Quaterniond RandomRotation(Rng& rng) {
  // Uniform on SO(3): normalised 4D Gaussian.
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  return q.normalized();
}

// Both volume methods must agree on every analytic case.
const IouVolumeMethod kMethods[] = {IouVolumeMethod::kClosedForm, IouVolumeMethod::kQhull};

Iou3dOptions With(IouVolumeMethod m) {
  Iou3dOptions o;
  o.method = m;
  return o;
}

TEST(Iou3d, PublishedReferenceValues) {
  for (IouVolumeMethod m : kMethods) {
    SCOPED_TRACE(IouVolumeMethodName(m));
    const Iou3dOptions o = With(m);
    // Identical unit cubes: 1.
    EXPECT_NEAR(Iou3d(UnitCube(), UnitCube(), o).iou, 1.0, 1e-9);
    // Shifted by half along x: I = 1/2, U = 3/2, IoU = 1/3.
    const Iou3dResult shifted = Iou3d(UnitCube(), UnitCube(Vec3(0.5, 0, 0)), o);
    EXPECT_NEAR(shifted.iou, 1.0 / 3.0, 1e-9);
    EXPECT_NEAR(shifted.intersection, 0.5, 1e-9);
    // Rotated 45 degrees about y: the cross-section is a regular octagon of area
    // 2 (sqrt 2 - 1); IoU = a / (2 - a) = 1 / sqrt 2 = 0.70711.
    const Box3 rot = MakeBox(Vec3::Ones(), Vec3::Zero(), AxisAngle(Vec3::UnitY(), M_PI / 4));
    const Iou3dResult r45 = Iou3d(UnitCube(), rot, o);
    EXPECT_NEAR(r45.intersection, 2.0 * (std::sqrt(2.0) - 1.0), 1e-9);
    EXPECT_NEAR(r45.iou, 1.0 / std::sqrt(2.0), 1e-9);
    // Touching faces: 0 (Qhull rejects the flat point set: status hull_failed, as CenterPose catches it).
    const Iou3dResult touch = Iou3d(UnitCube(), UnitCube(Vec3(1.0, 0, 0)), o);
    EXPECT_EQ(touch.iou, 0.0);
    if (m == IouVolumeMethod::kClosedForm) {
      EXPECT_TRUE(touch.ok()) << touch.message;
    }
    // Disjoint: 0.
    EXPECT_EQ(Iou3d(UnitCube(), UnitCube(Vec3(3.0, 0.2, 0)), o).iou, 0.0);
  }
}

TEST(Iou3d, NestedBoxesGiveTheVolumeRatio) {
  Rng rng(SeedFor(7, "iou-nested"));
  for (IouVolumeMethod m : kMethods) {
    SCOPED_TRACE(IouVolumeMethodName(m));
    // Small box well inside a big one, in an arbitrary pose, both rotated together
    // with arbitrary offsets that keep the small one inside (its bounding sphere
    // radius 0.45 < 1 - |offset|).
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Quaterniond q_outer = RandomRotation(rng);
      const Vec3 t_outer(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
      const Box3 outer = MakeBox(Vec3(2.0, 2.2, 2.4), t_outer, q_outer);
      const Vec3 off(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3));
      const Box3 inner = MakeBox(Vec3(0.5, 0.7, 0.3), t_outer + q_outer * off, RandomRotation(rng));
      const double ratio = inner.Volume() / outer.Volume();
      EXPECT_NEAR(Iou3d(outer, inner, With(m)).iou, ratio, 1e-9);
      EXPECT_NEAR(Iou3d(inner, outer, With(m)).iou, ratio, 1e-9);
    }
    // Nested sharing a face (coplanar, same outward normal): inner cube of side
    // 0.5 in the corner of a unit cube.
    const Box3 corner = MakeBox(Vec3(0.5, 0.5, 0.5), Vec3(0.25, 0.25, 0.25));
    EXPECT_NEAR(Iou3d(UnitCube(), corner, With(m)).iou, 0.125, 1e-9);
    EXPECT_NEAR(Iou3d(corner, UnitCube(), With(m)).iou, 0.125, 1e-9);
  }
}

TEST(Iou3d, CoplanarFacesAreCountedOnce) {
  for (IouVolumeMethod m : kMethods) {
    SCOPED_TRACE(IouVolumeMethodName(m));
    const Iou3dOptions o = With(m);
    // Two boxes on the same ground plane (bottoms coplanar), one rotated about y by
    // 30 degrees and shifted: compare with the same pair lifted so that no face is
    // shared: the cross-section is the same, so I scales with the common height.
    const Box3 a = MakeBox(Vec3(1.0, 1.0, 1.0), Vec3(0, 0.5, 0));
    const Box3 b = MakeBox(Vec3(0.8, 0.6, 1.2), Vec3(0.3, 0.3, 0.1), AxisAngle(Vec3::UnitY(), M_PI / 6));
    const Box3 b_tall = MakeBox(Vec3(0.8, 3.0, 1.2), Vec3(0.3, 0.5, 0.1), AxisAngle(Vec3::UnitY(), M_PI / 6));
    // b: bottom at y = 0 (shared with a), top at 0.6; b_tall spans beyond a in y,
    // so its intersection with a is the cross-section times 1.0.
    const double i_b = Iou3d(a, b, o).intersection;
    const double i_tall = Iou3d(a, b_tall, o).intersection;
    EXPECT_NEAR(i_b, 0.6 * i_tall, 1e-9);
    // Stacked boxes (top of one = bottom of the other, opposite normals): 0.
    EXPECT_EQ(Iou3d(a, MakeBox(Vec3(0.5, 0.5, 0.5), Vec3(0.1, 1.25, 0.1)), o).iou, 0.0);
    // Half-overlapping slabs sharing top and bottom planes, partially overlapping in x and z.
    const Box3 c = MakeBox(Vec3(1.0, 1.0, 1.0), Vec3(0.5, 0.5, 0.25));
    EXPECT_NEAR(Iou3d(a, c, o).intersection, 0.5 * 0.75, 1e-9);
  }
}

// Intersection volume by sampling uniformly inside `a` (seeded), with its
// binomial standard error.
struct McEstimate {
  double volume;
  double standard_error;
};
McEstimate MonteCarloIntersection(const Box3& a, const Box3& b, int samples, Rng& rng) {
  const Rigid3 b_from_target = b.target_from_box.Inverse();
  int inside = 0;
  for (int s = 0; s < samples; ++s) {
    const Vec3 local(rng.Uniform(-0.5, 0.5) * a.dims.x(), rng.Uniform(-0.5, 0.5) * a.dims.y(),
                     rng.Uniform(-0.5, 0.5) * a.dims.z());
    const Vec3 p = b_from_target * (a.target_from_box * local);
    if (std::abs(p.x()) <= 0.5 * b.dims.x() && std::abs(p.y()) <= 0.5 * b.dims.y() &&
        std::abs(p.z()) <= 0.5 * b.dims.z()) {
      ++inside;
    }
  }
  const double f = static_cast<double>(inside) / samples;
  return {a.Volume() * f, a.Volume() * std::sqrt(std::max(f * (1 - f), 1.0 / samples) / samples)};
}

TEST(Iou3d, AgreesWithMonteCarloOnRandomBoxes) {
  // 60 random overlapping pairs, 20000 samples each. Tolerance: 5 binomial
  // standard errors (a false failure has probability ~6e-7 per pair), plus the
  // sampling floor 1/samples in the variance for fractions near 0 or 1.
  Rng rng(SeedFor(11, "iou-montecarlo"));
  int checked = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const Box3 a = MakeBox(Vec3(rng.Uniform(0.2, 2), rng.Uniform(0.2, 2), rng.Uniform(0.2, 2)),
                           Vec3(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3)),
                           RandomRotation(rng));
    const Box3 b = MakeBox(Vec3(rng.Uniform(0.2, 2), rng.Uniform(0.2, 2), rng.Uniform(0.2, 2)),
                           Vec3(rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3), rng.Uniform(-0.3, 0.3)),
                           RandomRotation(rng));
    const Iou3dResult r = Iou3d(a, b);
    ASSERT_TRUE(r.ok()) << r.message;
    const McEstimate mc = MonteCarloIntersection(a, b, 20000, rng);
    EXPECT_NEAR(r.intersection, mc.volume, 5.0 * mc.standard_error) << "trial " << trial;
    if (r.intersection > 0) ++checked;
  }
  EXPECT_GE(checked, 50);  // the pairs really overlap
}

TEST(Iou3d, ClosedFormMatchesQhullOnRandomBoxes) {
  // Two independent volume computations of the same clipped geometry.
  Rng rng(SeedFor(12, "iou-qhull-cross"));
  for (int trial = 0; trial < 300; ++trial) {
    const Box3 a =
        MakeBox(Vec3(rng.Uniform(0.1, 2), rng.Uniform(0.1, 2), rng.Uniform(0.1, 2)),
                Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)), RandomRotation(rng));
    const Box3 b =
        MakeBox(Vec3(rng.Uniform(0.1, 2), rng.Uniform(0.1, 2), rng.Uniform(0.1, 2)),
                Vec3(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)), RandomRotation(rng));
    const Iou3dResult closed = Iou3d(a, b);
    const Iou3dResult hull = Iou3d(a, b, With(IouVolumeMethod::kQhull));
    EXPECT_NEAR(closed.iou, hull.iou, 1e-9) << "trial " << trial;
    EXPECT_NEAR(Iou3d(b, a).iou, closed.iou, 1e-12) << "symmetry of IoU, trial " << trial;
  }
}

TEST(Iou3d, AdversarialNearCoplanarBoxesAgreeWithExactClippingHull) {
  // Sizes and positions snapped to a 1/8 grid, quarter turns, arbitrary turns, and
  // jitters of 1e-9..1e-3 in rotation and position: shared planes, touching faces,
  // faces within the 1e-6 thickness. Reference: Objectron's kept points with exact
  // clipping (thickness 0) and Qhull's hull, which cannot double count. The closed
  // form differs from it only by the thickness rule (slivers thinner than 1e-6 count
  // as contact): observed <= 1.3e-6 over 100,000 cases; tolerance 5e-6.
  Rng rng(SeedFor(3, "iou-adversarial"));
  Iou3dOptions exact_hull;
  exact_hull.method = IouVolumeMethod::kQhull;
  exact_hull.plane_thickness = 0.0;
  auto make = [&]() {
    Box3 b;
    b.dims =
        Vec3(0.25 * (1 + rng.UniformInt(4)), 0.25 * (1 + rng.UniformInt(4)), 0.25 * (1 + rng.UniformInt(4)));
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    switch (rng.UniformInt(4)) {
      case 1:
        q = AxisAngle(Vec3::UnitY(), M_PI / 2 * rng.UniformInt(4));
        break;
      case 2:
        q = AxisAngle(Vec3::UnitY(), rng.Uniform(-M_PI, M_PI));
        break;
      case 3:
        q = RandomRotation(rng);
        break;
      default:
        break;
    }
    const double jitter = std::pow(10.0, -3.0 - 6.0 * rng.Uniform());
    if (rng.Bernoulli(0.5)) q = q * AxisAngle(Vec3(rng.Normal(), rng.Normal(), rng.Normal()), jitter);
    Vec3 t(0.125 * rng.UniformInt(5), 0.125 * rng.UniformInt(5), 0.125 * rng.UniformInt(5));
    if (rng.Bernoulli(0.3)) t += jitter * Vec3(rng.Normal(), rng.Normal(), rng.Normal());
    b.target_from_box = Rigid3(q, t);
    return b;
  };
  double worst = 0.0;
  for (int trial = 0; trial < 3000; ++trial) {
    const Box3 a = make(), b = make();
    const double closed = Iou3d(a, b).iou;
    EXPECT_NEAR(closed, Iou3d(a, b, exact_hull).iou, 5e-6) << "trial " << trial;
    EXPECT_NEAR(closed, Iou3d(b, a).iou, 5e-6) << "trial " << trial;
    worst = std::max(worst, std::abs(closed - Iou3d(a, b, exact_hull).iou));
  }
  std::printf("adversarial: max |closed form - exact-clipping hull| = %.3g\n", worst);
}

TEST(Iou3d, IsInvariantUnderACommonRigidMotion) {
  Rng rng(SeedFor(13, "iou-rigid"));
  for (int trial = 0; trial < 50; ++trial) {
    const Box3 a = MakeBox(Vec3(1, 0.5, 0.8), Vec3(0.1, 0, 0), RandomRotation(rng));
    const Box3 b = MakeBox(Vec3(0.7, 0.9, 0.6), Vec3(0, 0.2, 0.1), RandomRotation(rng));
    const Rigid3 g(RandomRotation(rng),
                   Vec3(rng.Uniform(-10, 10), rng.Uniform(-10, 10), rng.Uniform(-10, 10)));
    Box3 ga = a, gb = b;
    ga.target_from_box = g * a.target_from_box;
    gb.target_from_box = g * b.target_from_box;
    EXPECT_NEAR(Iou3d(a, b).iou, Iou3d(ga, gb).iou, 1e-10);
  }
}

TEST(Iou3d, ReproducesObjectronReferencePairs) {
  // 67 pairs with the IoU of Objectron's own iou.py. Keypoints are stored with 12
  // decimals, so boxes are exact to ~1e-12 and the IoU to ~1e-11; tolerance 1e-9.
  const Json j = ReadJsonFile(std::string(CPSIM_TEST_DATA_DIR) + "/reference/iou_pairs.json");
  const Json& pairs = j.at("pairs");
  ASSERT_EQ(pairs.size(), 67u);
  const JsonPath at("iou_pairs.json");
  double worst = 0.0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const Keypoints3 a = GetKeypoints3(pairs[i].at("a"), at[i] / "a");
    const Keypoints3 b = GetKeypoints3(pairs[i].at("b"), at[i] / "b");
    const double expected = pairs[i].at("iou").get<double>();
    const Iou3dResult closed = Iou3dKeypoints(a, b);
    const Iou3dResult hull = Iou3dKeypoints(a, b, With(IouVolumeMethod::kQhull));
    EXPECT_NEAR(closed.iou, expected, 1e-9) << "pair " << i;
    EXPECT_NEAR(hull.iou, expected, 1e-9) << "pair " << i << " (qhull)";
    worst = std::max(worst, std::abs(closed.iou - expected));
  }
  RecordProperty("max_abs_difference", std::to_string(worst));
  std::printf("iou_pairs.json: max |closed form - Objectron| = %.3g\n", worst);
}

TEST(Iou3d, DegenerateInputsGiveDefinedResults) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Zero-volume box (all keypoints at one point).
  Keypoints3 point;
  point.fill(Vec3(0.1, 0.2, 0.3));
  const Iou3dResult zero = Iou3dKeypoints(point, UnitCube().Keypoints());
  EXPECT_EQ(zero.iou, 0.0);
  EXPECT_EQ(zero.status, Iou3dStatus::kDegenerateBox);
  EXPECT_EQ(zero.message, "a box is flat or has zero volume: IoU set to 0");
  EXPECT_EQ(zero.ToString().rfind("Iou3dResult(status=degenerate_box, iou=0, ", 0), 0u) << zero.ToString();
  // Flat box (zero height) identical to itself: defined as 0.
  const Box3 flat = MakeBox(Vec3(1, 0, 1));
  EXPECT_EQ(Iou3d(flat, flat).iou, 0.0);
  EXPECT_EQ(Iou3d(flat, flat).status, Iou3dStatus::kDegenerateBox);
  EXPECT_EQ(Iou3d(UnitCube(), MakeBox(Vec3(1, -1, 1))).status, Iou3dStatus::kDegenerateBox);
  // NaN keypoints.
  Keypoints3 bad = UnitCube().Keypoints();
  bad[4].y() = nan;
  const Iou3dResult r = Iou3dKeypoints(bad, UnitCube().Keypoints());
  EXPECT_EQ(r.iou, 0.0);
  EXPECT_EQ(r.status, Iou3dStatus::kNonFinite);
  // NaN in a Box3 (translation, dims) and infinite dims.
  EXPECT_EQ(Iou3d(UnitCube(Vec3(nan, 0, 0)), UnitCube()).status, Iou3dStatus::kNonFinite);
  EXPECT_EQ(Iou3d(MakeBox(Vec3(1, INFINITY, 1)), UnitCube()).status, Iou3dStatus::kNonFinite);
  for (IouVolumeMethod m : kMethods) {
    EXPECT_EQ(Iou3d(UnitCube(Vec3(nan, 0, 0)), UnitCube(), With(m)).iou, 0.0);
  }
  // Options are validated.
  Iou3dOptions o;
  o.plane_thickness = -1;
  EXPECT_THROW(o.Check(), InputError);
}

// Area of the unit square [-1/2, 1/2]^2 intersected with the same square rotated
// by t about its centre, by 2D polygon clipping written independently here.
double RotatedSquareOverlap(double t) {
  std::vector<Vec2> poly = {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
  for (int e = 0; e < 4; ++e) {
    const double ang = t + e * M_PI / 2;
    const Vec2 n(std::cos(ang), std::sin(ang));  // half-plane n . p <= 1/2
    std::vector<Vec2> out;
    for (size_t i = 0; i < poly.size(); ++i) {
      const Vec2 p = poly[i], q = poly[(i + 1) % poly.size()];
      const double dp = 0.5 - n.dot(p), dq = 0.5 - n.dot(q);
      if (dp >= 0) out.push_back(p);
      if ((dp >= 0) != (dq >= 0)) out.push_back(p + (dp / (dp - dq)) * (q - p));
    }
    poly = out;
  }
  double area = 0;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 p = poly[i], q = poly[(i + 1) % poly.size()];
    area += p.x() * q.y() - p.y() * q.x();
  }
  return std::abs(area) / 2;
}

TEST(Iou3d, NearlyCoplanarFacesAreClippedExactly) {
  // Unit cube against itself rotated about y by tiny to small angles: the side
  // faces are nearly coplanar (within the 1e-6 thickness for the smallest angles)
  // while top and bottom are exactly coplanar. I = overlap of the squares x 1.
  // Tolerance 1e-10: where two edges are nearly parallel (angle t) their crossing
  // point moves by rounding / t along the edge, ~3e-11 at t = 3e-6, in both
  // computations.
  for (double theta : {1e-9, 1e-7, 1e-6, 3e-6, 1e-4, 1e-2, 0.3}) {
    const Box3 r = MakeBox(Vec3::Ones(), Vec3::Zero(), AxisAngle(Vec3::UnitY(), theta));
    EXPECT_NEAR(Iou3d(UnitCube(), r).intersection, RotatedSquareOverlap(theta), 1e-10) << "theta " << theta;
  }
  // Tilt about x by a small angle with a shift: faces nearly coplanar with a real
  // crossing; compare with Qhull on the same kept points.
  for (double theta : {2e-6, 1e-5, 1e-3}) {
    const Box3 r = MakeBox(Vec3(1, 1, 1), Vec3(0.3, 0.0, 0.2), AxisAngle(Vec3::UnitX(), theta));
    EXPECT_NEAR(Iou3d(UnitCube(), r).iou, Iou3d(UnitCube(), r, With(IouVolumeMethod::kQhull)).iou, 1e-6)
        << "theta " << theta;
  }
}

TEST(SymmetricIou3d, CylinderLikeBoxRecoversAnyRotationWithinTheStep) {
  // A box with a square cross-section (x = z) is symmetric under 90 degree turns;
  // the sweep of N = 100 steps of 3.6 degrees finds, for a prediction rotated by
  // phi, the grid angle nearest to -phi (mod 90 degrees): the best IoU equals the
  // IoU of the residual rotation, and is 1 when phi is a multiple of the step.
  const Box3 gt = MakeBox(Vec3(0.3, 0.8, 0.3), Vec3(0.1, -0.2, 2.0), AxisAngle(Vec3(0.2, 1, 0.1), 0.4));
  const double step = 2 * M_PI / 100;
  for (double phi : {0.0, 0.3, 1.234, 2.0, 3.0, -2.5, 7 * step, 23 * step}) {
    const Box3 pred = RotateBoxAboutUp(gt, phi);
    const SymmetricIouResult s = SymmetricIou3d(pred, gt, 100);
    // Residual: the smallest |phi + 2 pi i / N| modulo pi / 2.
    double residual = INFINITY;
    for (int i = 0; i < 100; ++i) {
      double r = std::remainder(phi + step * i, M_PI / 2);
      residual = std::min(residual, std::abs(r));
    }
    const double expected = Iou3d(RotateBoxAboutUp(gt, residual), gt).iou;
    EXPECT_NEAR(s.best.iou, expected, 1e-9) << "phi " << phi;
    EXPECT_GE(s.best.iou, Iou3d(RotateBoxAboutUp(gt, step / 2), gt).iou - 1e-12);
    if (std::abs(std::remainder(phi, step)) < 1e-12) {
      EXPECT_NEAR(s.best.iou, 1.0, 1e-9) << "phi " << phi;
    }
    EXPECT_NEAR(s.best_angle_rad, step * s.best_index, 1e-15);
  }
  // rotations = 1 is the plain IoU.
  const Box3 pred = RotateBoxAboutUp(gt, 0.3);
  EXPECT_EQ(SymmetricIou3d(pred, gt, 1).best.iou, Iou3d(pred, gt).iou);
  EXPECT_EQ(SymmetricIou3d(pred, gt, 1).best_index, 0);
}

TEST(SymmetricIou3d, UsesTwoPiOverNNotLinspace) {
  // docs/reference.md, Defects item 8: with N = 4 the angles are 0, 90, 180, 270 degrees (linspace(0, 2pi, 4)
  // would give 0, 120, 240, 360). A cube-like box with square cross-section rotated
  // by 90 degrees is recovered exactly only with 2 pi i / N.
  const Box3 gt = MakeBox(Vec3(0.5, 1.0, 2.0));
  const Box3 pred = RotateBoxAboutUp(gt, M_PI / 2);  // the long axis now along x
  const SymmetricIouResult s = SymmetricIou3d(pred, gt, 4);
  EXPECT_NEAR(s.best.iou, 1.0, 1e-12);
  EXPECT_TRUE(s.best_index == 1 || s.best_index == 3);
}

TEST(RotateBoxAboutUp, KeepsCentreAndUpAxis) {
  const Box3 b = MakeBox(Vec3(0.4, 0.9, 0.2), Vec3(1, 2, 3), AxisAngle(Vec3(1, 2, 3), 0.7));
  const Box3 r = RotateBoxAboutUp(b, 1.1);
  const Keypoints3 kb = b.Keypoints(), kr = r.Keypoints();
  EXPECT_TRUE(testing::VecNear(kr[0], kb[0], 1e-12));
  EXPECT_TRUE(testing::VecNear(Vec3(kr[3] - kr[1]), Vec3(kb[3] - kb[1]), 1e-12));
  // Corner 5 - corner 1 (the x edge) turned by 1.1 rad about the up axis.
  const Vec3 up = (kb[3] - kb[1]).normalized();
  const Vec3 x0 = kb[5] - kb[1], x1 = kr[5] - kr[1];
  EXPECT_NEAR(std::atan2(up.dot(x1.cross(x0) * -1.0), x0.dot(x1)), 1.1, 1e-12);
}

}  // namespace
}  // namespace cpsim
