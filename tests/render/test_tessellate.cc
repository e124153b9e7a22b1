// Tessellation (sim/render/tessellate.h): vertices on the analytic surface,
// analytic unit normals, the stated deviation bound holds and is nearly
// attained, meshes stay inside the analytic bounding box and reach it, closed
// primitives are closed and outward oriented, volumes are consistent.
// Distances use exact signed distance functions of the analytic primitives.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <tuple>

#include "pipeline/core/error.h"
#include "sim/render/tessellate.h"

namespace cpsim::sim {
namespace {

using V3 = Eigen::Vector3d;

double Length2(double a, double b) { return std::sqrt(a * a + b * b); }

// Signed distance to the analytic primitive (local frame).
double Sdf(const Primitive& p, const V3& q) {
  switch (p.type) {
    case Primitive::Type::kSphere:
      return q.norm() - p.radius;
    case Primitive::Type::kBox: {
      const V3 d = q.cwiseAbs() - p.half_extents;
      return d.cwiseMax(0.0).norm() + std::min(d.maxCoeff(), 0.0);
    }
    case Primitive::Type::kQuad: {
      const double dx = std::max(0.0, std::abs(q.x()) - p.half_extents.x());
      const double dz = std::max(0.0, std::abs(q.z()) - p.half_extents.z());
      return std::sqrt(q.y() * q.y() + dx * dx + dz * dz);
    }
    case Primitive::Type::kCylinder: {
      const double dx = Length2(q.x(), q.z()) - p.radius, dy = std::abs(q.y()) - p.half_height;
      return std::min(std::max(dx, dy), 0.0) + Length2(std::max(dx, 0.0), std::max(dy, 0.0));
    }
    case Primitive::Type::kFrustum: {  // Quilez's capped cone, r1 at -h, r2 at +h
      const double h = p.half_height, r1 = p.radius, r2 = p.radius_top;
      const Eigen::Vector2d qq(Length2(q.x(), q.z()), q.y());
      const Eigen::Vector2d k1(r2, h), k2(r2 - r1, 2 * h);
      const Eigen::Vector2d ca(qq.x() - std::min(qq.x(), qq.y() < 0 ? r1 : r2), std::abs(qq.y()) - h);
      const Eigen::Vector2d cb = qq - k1 + k2 * std::clamp((k1 - qq).dot(k2) / k2.squaredNorm(), 0.0, 1.0);
      const double s = (cb.x() < 0 && ca.y() < 0) ? -1.0 : 1.0;
      return s * std::sqrt(std::min(ca.squaredNorm(), cb.squaredNorm()));
    }
    case Primitive::Type::kTorus:
      return Length2(Length2(q.x(), q.z()) - p.radius, q.y()) - p.minor_radius;
    case Primitive::Type::kCapsule: {
      const double y = std::clamp(q.y(), -p.half_height, p.half_height);
      return (q - V3(0, y, 0)).norm() - p.radius;
    }
    case Primitive::Type::kMesh:
      return 0.0;
  }
  return 0.0;
}

double AnalyticVolume(const Primitive& p) {
  const double pi = std::numbers::pi;
  switch (p.type) {
    case Primitive::Type::kSphere:
      return 4.0 / 3.0 * pi * std::pow(p.radius, 3);
    case Primitive::Type::kBox:
      return 8.0 * p.half_extents.prod();
    case Primitive::Type::kCylinder:
      return pi * p.radius * p.radius * 2 * p.half_height;
    case Primitive::Type::kFrustum: {
      const double a = p.radius, b = p.radius_top;
      return pi * 2 * p.half_height / 3.0 * (a * a + a * b + b * b);
    }
    case Primitive::Type::kTorus:
      return 2 * pi * pi * p.radius * p.minor_radius * p.minor_radius;
    case Primitive::Type::kCapsule:
      return pi * p.radius * p.radius * (2 * p.half_height + 4.0 / 3.0 * p.radius);
    default:
      return 0.0;
  }
}

std::vector<Primitive> Primitives() {
  std::vector<Primitive> out;
  Primitive p;
  p.type = Primitive::Type::kBox;
  p.half_extents = V3(0.05, 0.1, 0.025);
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kSphere;
  p.radius = 0.035;
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kCylinder;
  p.radius = 0.04;
  p.half_height = 0.05;
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kFrustum;
  p.radius = 0.035;
  p.radius_top = 0.012;
  p.half_height = 0.02;
  out.push_back(p);
  p.radius_top = 0.0;  // a cone
  out.push_back(p);
  p.radius = 0.0;  // an inverted cone (apex at the bottom)
  p.radius_top = 0.03;
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kTorus;
  p.radius = 0.025;
  p.minor_radius = 0.007;
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kCapsule;
  p.radius = 0.015;
  p.half_height = 0.03;
  out.push_back(p);
  p.half_height = 0.0;  // a sphere-like capsule
  out.push_back(p);
  p = Primitive();
  p.type = Primitive::Type::kQuad;
  p.half_extents = V3(0.3, 0.0, 0.2);
  out.push_back(p);
  return out;
}

std::string Name(const Primitive& p) {
  static const char* names[] = {"box", "cylinder", "frustum", "sphere", "torus", "capsule", "quad", "mesh"};
  return names[static_cast<int>(p.type)];
}

bool Closed(const Primitive& p) { return p.type != Primitive::Type::kQuad; }
bool Convex(const Primitive& p) {
  return p.type != Primitive::Type::kTorus && p.type != Primitive::Type::kQuad;
}

TEST(Tessellate, SurfaceNormalsDeviationBoundsAndClosure) {
  TessellationOptions opt;
  opt.max_deviation = 1e-4;
  for (const Primitive& p : Primitives()) {
    SCOPED_TRACE(Name(p) + " r=" + std::to_string(p.radius) + " rt=" + std::to_string(p.radius_top));
    const TessellatedMesh m = Tessellate(p, opt);
    const double size = m.local_bounds.sizes().maxCoeff();
    ASSERT_FALSE(m.triangles.empty());
    ASSERT_EQ(m.parts.size(), m.triangles.size());
    ASSERT_EQ(m.normals.size(), m.positions.size());
    EXPECT_LE(m.max_deviation, opt.max_deviation);
    // Vertices on the surface, unit normals, inside the analytic bounds, and
    // the vertex bounding box is the analytic one.
    Eigen::AlignedBox3d vb;
    for (size_t i = 0; i < m.positions.size(); ++i) {
      const V3 v = m.positions[i].cast<double>();
      ASSERT_LT(std::abs(Sdf(p, v)), 1e-7 * (1 + size)) << "vertex " << i;
      ASSERT_NEAR(m.normals[i].norm(), 1.0, 1e-6);
      ASSERT_TRUE(m.local_bounds.exteriorDistance(v) < 1e-7) << "vertex " << i << " outside the bounds";
      vb.extend(v);
    }
    EXPECT_LT((vb.min() - m.local_bounds.min()).cwiseAbs().maxCoeff(), 1e-7);
    EXPECT_LT((vb.max() - m.local_bounds.max()).cwiseAbs().maxCoeff(), 1e-7);

    // Deviation: sample each triangle; the bound holds and is nearly attained.
    double measured = 0, volume = 0, area = 0;
    std::map<std::tuple<float, float, float, float, float, float>, int> edges;
    for (size_t f = 0; f < m.triangles.size(); ++f) {
      const auto& t = m.triangles[f];
      const V3 a = m.positions[t[0]].cast<double>(), b = m.positions[t[1]].cast<double>(),
               c = m.positions[t[2]].cast<double>();
      for (int i = 0; i <= 6; ++i) {
        for (int j = 0; i + j <= 6; ++j) {
          const V3 q = a + (b - a) * (i / 6.0) + (c - a) * (j / 6.0);
          measured = std::max(measured, std::abs(Sdf(p, q)));
        }
      }
      // Outward: the face normal agrees with its vertex normals.
      const V3 fn = (b - a).cross(c - a).normalized();
      for (int k = 0; k < 3; ++k) ASSERT_GT(fn.dot(m.normals[t[k]].cast<double>()), 0.5) << "triangle " << f;
      volume += a.dot(b.cross(c)) / 6.0;
      area += 0.5 * (b - a).cross(c - a).norm();
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3f& u = m.positions[t[k]];
        const Eigen::Vector3f& v = m.positions[t[(k + 1) % 3]];
        ++edges[{u.x(), u.y(), u.z(), v.x(), v.y(), v.z()}];
      }
    }
    // Slack: the float rounding of the stored vertices.
    EXPECT_LE(measured, m.max_deviation * (1 + 1e-3) + 1e-7 * (1 + size))
        << "measured deviation above the bound";
    if (m.segments > 0) {
      EXPECT_GE(measured, 0.5 * m.max_deviation) << "the bound is far from tight";
    }
    if (Closed(p)) {
      // Every directed edge has exactly one opposite twin: closed and consistently oriented.
      for (const auto& [e, count] : edges) {
        const auto& [x0, y0, z0, x1, y1, z1] = e;
        ASSERT_EQ(count, 1);
        auto twin = edges.find({x1, y1, z1, x0, y0, z0});
        ASSERT_TRUE(twin != edges.end()) << "open edge";
      }
      // Every surface point is within max_deviation of the mesh, so the volumes
      // differ by at most max_deviation times the area; a convex body contains
      // its inscribed mesh.
      const double exact = AnalyticVolume(p);
      EXPECT_GT(volume, 0.0);
      if (Convex(p)) {
        EXPECT_LE(volume, exact * (1 + 1e-6));
      }
      EXPECT_NEAR(volume, exact, m.max_deviation * area * 1.01 + 1e-6 * exact);  // + float rounding
    }
    std::printf("%-8s %6zu triangles, %4d segments, deviation bound %.3g m, measured %.3g m\n",
                Name(p).c_str(), m.triangles.size(), m.segments, m.max_deviation, measured);
  }
}

TEST(Tessellate, SphereNormalsAreRadial) {
  Primitive p;
  p.type = Primitive::Type::kSphere;
  p.radius = 0.2;
  const TessellatedMesh m = Tessellate(p, TessellationOptions());
  for (size_t i = 0; i < m.positions.size(); ++i) {
    ASSERT_LT((m.normals[i] - m.positions[i] / 0.2f).norm(), 1e-6);
  }
}

TEST(Tessellate, SegmentCountsFollowTheDeviation) {
  TessellationOptions opt;
  for (double r : {0.001, 0.01, 0.05, 0.3, 2.0}) {
    for (double eps : {1e-5, 1e-4, 1e-3}) {
      const int n = CircleSegments(r, eps, opt);
      EXPECT_EQ(n % 4, 0);
      EXPECT_GE(n, opt.min_segments);
      EXPECT_LE(n, opt.max_segments);
      if (n < opt.max_segments) {
        EXPECT_LE(r * (1 - std::cos(std::numbers::pi / n)), eps);
      }
      if (n > 12 && n < opt.max_segments) {  // and no smaller multiple of 4 would do
        EXPECT_GT(r * (1 - std::cos(std::numbers::pi / (n - 4))), eps);
      }
      const int ns = SphereSegments(r, eps, opt);
      if (ns < opt.max_segments) {
        EXPECT_LE(r * std::pow(std::sin(std::numbers::pi / ns), 2), eps);
      }
    }
  }
  // The cap: a huge sphere at the default cap reports the deviation it reaches.
  Primitive big;
  big.type = Primitive::Type::kSphere;
  big.radius = 100.0;
  const TessellatedMesh m = Tessellate(big, opt);
  EXPECT_EQ(m.segments, 512);
  EXPECT_NEAR(m.max_deviation, 100.0 * std::pow(std::sin(std::numbers::pi / 512), 2), 1e-12);
  EXPECT_GT(m.max_deviation, opt.max_deviation);
}

TEST(Tessellate, MeshScaleTransformsPositionsAndNormals) {
  auto mesh = std::make_shared<TriangleMesh>();
  mesh->positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh->normals = {{1, 1, 0}, {1, 1, 0}, {0, 0, 1}};
  mesh->uvs = {{0, 0}, {1, 0}, {0, 1}};
  mesh->triangles = {{0, 1, 2}};
  Primitive p;
  p.type = Primitive::Type::kMesh;
  p.mesh = mesh;
  p.mesh_scale = V3(2, 1, 1);
  const TessellatedMesh m = Tessellate(p, TessellationOptions());
  EXPECT_LT((m.positions[1] - Eigen::Vector3f(2, 0, 0)).norm(), 1e-7);
  // Normals transform by the inverse transpose: (1, 1, 0) -> (1/2, 1, 0), normalised.
  EXPECT_LT((m.normals[0] - Eigen::Vector3f(0.5f, 1.0f, 0.0f).normalized()).norm(), 1e-6);
  EXPECT_LT((m.normals[2] - Eigen::Vector3f(0, 0, 1)).norm(), 1e-7);
  EXPECT_EQ(m.uvs.size(), 3u);
  EXPECT_EQ(m.max_deviation, 0.0);
  EXPECT_LT((m.local_bounds.max() - V3(2, 1, 0)).norm(), 1e-12);
}

TEST(Tessellate, OptionsAreChecked) {
  TessellationOptions o;
  o.max_deviation = 0.0;
  EXPECT_THROW(o.Check(), InputError);
  o = TessellationOptions();
  o.min_segments = 4;
  EXPECT_THROW(o.Check(), InputError);
  o = TessellationOptions();
  o.max_segments = 8;
  EXPECT_THROW(o.Check(), InputError);
  try {
    o.Check();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_segments"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cpsim::sim
