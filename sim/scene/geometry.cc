#include "sim/scene/geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "pipeline/core/error.h"

namespace cpsim::sim {
namespace {

// |projection| of a unit disk with unit normal `a` onto each coordinate axis.
Vec3 DiskSpread(const Vec3& a) {
  return Vec3(std::sqrt(std::max(0.0, 1.0 - a.x() * a.x())), std::sqrt(std::max(0.0, 1.0 - a.y() * a.y())),
              std::sqrt(std::max(0.0, 1.0 - a.z() * a.z())));
}

// Distance in the plane from q to the segment [a, b].
double SegmentDistance2(const Vec2& q, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = 0.0;
  if (len2 > 0.0) t = std::clamp((q - a).dot(ab) / len2, 0.0, 1.0);
  return (q - (a + t * ab)).norm();
}

// Distance from the (radial rho >= 0, axial y) point to the profile of a capped
// frustum: bottom cap, side, top cap (the axis itself is not a surface).
double FrustumProfileDistance(double rho, double y, double r0, double r1, double hh) {
  const Vec2 q(rho, y);
  const Vec2 b0(0.0, -hh), b1(r0, -hh), t1(r1, hh), t0(0.0, hh);
  return std::min({SegmentDistance2(q, b0, b1), SegmentDistance2(q, b1, t1), SegmentDistance2(q, t1, t0)});
}

// Closest point on triangle abc to p (Ericson, "Real-Time Collision Detection", 5.1.5).
Vec3 ClosestPointOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = va + vb + vc;
  if (!(denom > 0.0)) {
    // Degenerate (zero-area) triangle: nearest of its three edges.
    const Vec3 cands[3] = {
        a + std::clamp(ab.dot(ap) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0) * ab,
        a + std::clamp(ac.dot(ap) / std::max(ac.squaredNorm(), 1e-300), 0.0, 1.0) * ac,
        b + std::clamp((c - b).dot(bp) / std::max((c - b).squaredNorm(), 1e-300), 0.0, 1.0) * (c - b)};
    Vec3 best = cands[0];
    for (const Vec3& x : cands) {
      if ((x - p).squaredNorm() < (best - p).squaredNorm()) best = x;
    }
    return best;
  }
  const double v = vb / denom, w = vc / denom;
  return a + ab * v + ac * w;
}

Vec3 MeshVertex(const Primitive& p, std::uint32_t index) {
  return p.mesh->positions[index].cast<double>().cwiseProduct(p.mesh_scale);
}

}  // namespace

std::string Aabb::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "Aabb([" << min.transpose() << "] - [" << max.transpose() << "])";
  return os.str();
}

Aabb PrimitiveBounds(const Primitive& p) {
  const Mat3 r = p.object_from_primitive.RotationMatrix();
  const Vec3 c = p.object_from_primitive.translation;
  const Vec3 a = r.col(1);  // local y axis in the object frame
  Aabb box;
  auto symmetric = [&](const Vec3& half) {
    box.min = c - half;
    box.max = c + half;
  };
  switch (p.type) {
    case Primitive::Type::kBox:
      symmetric(r.cwiseAbs() * p.half_extents);
      break;
    case Primitive::Type::kSphere:
      symmetric(Vec3::Constant(p.radius));
      break;
    case Primitive::Type::kCylinder:
      symmetric(p.half_height * a.cwiseAbs() + p.radius * DiskSpread(a));
      break;
    case Primitive::Type::kCapsule:
      symmetric(p.half_height * a.cwiseAbs() + Vec3::Constant(p.radius));
      break;
    case Primitive::Type::kTorus:
      symmetric(p.radius * DiskSpread(a) + Vec3::Constant(p.minor_radius));
      break;
    case Primitive::Type::kFrustum: {
      const Vec3 s = DiskSpread(a);
      const Vec3 lo = -p.half_height * a, hi = p.half_height * a;
      box.max = c + (lo + p.radius * s).cwiseMax(hi + p.radius_top * s);
      box.min = c + (lo - p.radius * s).cwiseMin(hi - p.radius_top * s);
      break;
    }
    case Primitive::Type::kQuad:
      symmetric(r.col(0).cwiseAbs() * p.half_extents.x() + r.col(2).cwiseAbs() * p.half_extents.z());
      break;
    case Primitive::Type::kMesh:
      if (p.mesh) {
        for (const auto& tri : p.mesh->triangles) {
          for (std::uint32_t idx : tri) box.Extend(p.object_from_primitive * MeshVertex(p, idx));
        }
      }
      break;
  }
  return box;
}

Aabb PartsBounds(const std::vector<Primitive>& parts) {
  Aabb box;
  for (const Primitive& p : parts) box.Extend(PrimitiveBounds(p));
  return box;
}

double PrimitiveSurfaceDistance(const Primitive& p, const Vec3& p_object) {
  const Vec3 q = p.object_from_primitive.Inverse() * p_object;
  const double rho = std::hypot(q.x(), q.z());
  switch (p.type) {
    case Primitive::Type::kBox: {
      const Vec3 d = q.cwiseAbs() - p.half_extents;
      const double outside = d.cwiseMax(0.0).norm();
      const double inside = std::min(d.maxCoeff(), 0.0);
      return std::abs(outside + inside);
    }
    case Primitive::Type::kSphere:
      return std::abs(q.norm() - p.radius);
    case Primitive::Type::kCylinder:
      return FrustumProfileDistance(rho, q.y(), p.radius, p.radius, p.half_height);
    case Primitive::Type::kFrustum:
      return FrustumProfileDistance(rho, q.y(), p.radius, p.radius_top, p.half_height);
    case Primitive::Type::kCapsule: {
      const double y = std::clamp(q.y(), -p.half_height, p.half_height);
      return std::abs((q - Vec3(0.0, y, 0.0)).norm() - p.radius);
    }
    case Primitive::Type::kTorus:
      return std::abs(std::hypot(rho - p.radius, q.y()) - p.minor_radius);
    case Primitive::Type::kQuad: {
      const double dx = std::max(std::abs(q.x()) - p.half_extents.x(), 0.0);
      const double dz = std::max(std::abs(q.z()) - p.half_extents.z(), 0.0);
      return std::sqrt(dx * dx + q.y() * q.y() + dz * dz);
    }
    case Primitive::Type::kMesh: {
      double best = std::numeric_limits<double>::infinity();
      if (!p.mesh) return best;
      for (const auto& tri : p.mesh->triangles) {
        const Vec3 a = MeshVertex(p, tri[0]), b = MeshVertex(p, tri[1]), c = MeshVertex(p, tri[2]);
        best = std::min(best, (ClosestPointOnTriangle(q, a, b, c) - q).squaredNorm());
      }
      return std::sqrt(best);
    }
  }
  return std::numeric_limits<double>::infinity();
}

double SurfaceDistance(const ObjectInstance& object, const Vec3& p_object) {
  double best = std::numeric_limits<double>::infinity();
  for (const Primitive& p : object.parts) best = std::min(best, PrimitiveSurfaceDistance(p, p_object));
  return best;
}

bool InsideSolidPart(const ObjectInstance& object, const Vec3& p_object) {
  for (const Primitive& p : object.parts) {
    const Vec3 q = p.object_from_primitive.Inverse() * p_object;
    const double rho = std::hypot(q.x(), q.z());
    bool inside = false;
    switch (p.type) {
      case Primitive::Type::kBox:
        inside = (q.cwiseAbs() - p.half_extents).maxCoeff() <= 0.0;
        break;
      case Primitive::Type::kSphere:
        inside = q.norm() <= p.radius;
        break;
      case Primitive::Type::kCylinder:
        inside = std::abs(q.y()) <= p.half_height && rho <= p.radius;
        break;
      case Primitive::Type::kFrustum: {
        const double t = (q.y() + p.half_height) / (2.0 * p.half_height);
        inside = std::abs(q.y()) <= p.half_height && rho <= p.radius + t * (p.radius_top - p.radius);
        break;
      }
      case Primitive::Type::kCapsule: {
        const double y = std::clamp(q.y(), -p.half_height, p.half_height);
        inside = (q - Vec3(0.0, y, 0.0)).norm() <= p.radius;
        break;
      }
      case Primitive::Type::kTorus:
        inside = std::hypot(rho - p.radius, q.y()) <= p.minor_radius;
        break;
      case Primitive::Type::kQuad:
      case Primitive::Type::kMesh:
        break;
    }
    if (inside) return true;
  }
  return false;
}

Eigen::Quaterniond RotationFromYTo(const Vec3& axis) {
  const Vec3 a = axis.normalized();
  if (a.y() < -1.0 + 1e-12) return Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Vec3::UnitX()));
  return Eigen::Quaterniond::FromTwoVectors(Vec3::UnitY(), a);
}

Rigid3 SegmentPlacement(const Vec3& from, const Vec3& to) {
  const Vec3 d = to - from;
  CPSIM_CHECK(d.norm() > 0.0, "SegmentPlacement: zero-length segment");
  return Rigid3(RotationFromYTo(d), 0.5 * (from + to));
}

void TransformParts(const Rigid3& target_from_object, std::vector<Primitive>* parts) {
  for (Primitive& p : *parts) p.object_from_primitive = target_from_object * p.object_from_primitive;
}

void ScaleParts(double factor, std::vector<Primitive>* parts) {
  CPSIM_CHECK(factor > 0.0 && std::isfinite(factor), "ScaleParts: factor must be positive");
  for (Primitive& p : *parts) {
    p.object_from_primitive.translation *= factor;
    p.half_extents *= factor;
    p.radius *= factor;
    p.radius_top *= factor;
    p.minor_radius *= factor;
    p.half_height *= factor;
    p.mesh_scale *= factor;
  }
}

bool OrientedBoxesOverlap(const Rigid3& world_from_a, const Vec3& dims_a, const Rigid3& world_from_b,
                          const Vec3& dims_b, double margin) {
  const Mat3 ra = world_from_a.RotationMatrix(), rb = world_from_b.RotationMatrix();
  const Vec3 ha = 0.5 * dims_a + Vec3::Constant(margin), hb = 0.5 * dims_b + Vec3::Constant(margin);
  const Vec3 t = world_from_b.translation - world_from_a.translation;
  auto separated = [&](const Vec3& axis) {
    const double n = axis.norm();
    if (n < 1e-9) return false;  // parallel edges: covered by the face axes
    const Vec3 l = axis / n;
    const double r_a = (ra.transpose() * l).cwiseAbs().dot(ha);
    const double r_b = (rb.transpose() * l).cwiseAbs().dot(hb);
    return std::abs(t.dot(l)) >= r_a + r_b;
  };
  for (int i = 0; i < 3; ++i) {
    if (separated(ra.col(i)) || separated(rb.col(i))) return false;
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (separated(ra.col(i).cross(rb.col(j)))) return false;
    }
  }
  return true;
}

bool PointInBox(const Rigid3& world_from_box, const Vec3& dims, const Vec3& p_world, double margin) {
  const Vec3 q = world_from_box.Inverse() * p_world;
  return ((q.cwiseAbs() - 0.5 * dims).array() <= margin).all();
}

}  // namespace cpsim::sim
