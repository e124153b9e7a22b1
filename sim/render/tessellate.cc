#include "sim/render/tessellate.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "pipeline/core/error.h"

namespace cpsim::sim {
namespace {

constexpr double kPi = std::numbers::pi;

int RoundUp4(int n) { return (n + 3) / 4 * 4; }
int RoundDown4(int n) { return n / 4 * 4; }

int ClampSegments(double wanted, const TessellationOptions& options) {
  const int lo = RoundUp4(options.min_segments);
  const int hi = std::max(lo, RoundDown4(options.max_segments));
  if (!(wanted < hi)) return hi;  // also catches NaN / inf
  return std::clamp(RoundUp4(static_cast<int>(std::ceil(wanted))), lo, hi);
}

// cos and sin of 2 pi k / n, exact at multiples of a quarter turn.
void CosSin(int k, int n, double* c, double* s) {
  k = ((k % n) + n) % n;
  if ((4 * k) % n == 0) {
    const int q = 4 * k / n;
    static constexpr double kC[4] = {1, 0, -1, 0};
    static constexpr double kS[4] = {0, 1, 0, -1};
    *c = kC[q];
    *s = kS[q];
    return;
  }
  const double a = 2.0 * kPi * k / n;
  *c = std::cos(a);
  *s = std::sin(a);
}

// cos and sin of pi i / m (a polar angle), exact at 0, pi/2 and pi.
void PolarCosSin(int i, int m, double* c, double* s) {
  if (i == 0) {
    *c = 1;
    *s = 0;
  } else if (i == m) {
    *c = -1;
    *s = 0;
  } else if (2 * i == m) {
    *c = 0;
    *s = 1;
  } else {
    const double a = kPi * i / m;
    *c = std::cos(a);
    *s = std::sin(a);
  }
}

class MeshBuilder {
 public:
  explicit MeshBuilder(TessellatedMesh* mesh) : m_(*mesh) {}

  std::uint32_t Vertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
    m_.positions.push_back(p.cast<float>());
    m_.normals.push_back(n.normalized().cast<float>());
    return static_cast<std::uint32_t>(m_.positions.size() - 1);
  }

  // Adds a triangle oriented so that its face normal agrees with the vertex
  // normals; skips triangles with coincident vertices (poles, apexes).
  void Triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c, SurfacePart part) {
    const Eigen::Vector3f& pa = m_.positions[a];
    const Eigen::Vector3f& pb = m_.positions[b];
    const Eigen::Vector3f& pc = m_.positions[c];
    if (pa == pb || pb == pc || pa == pc) return;
    const Eigen::Vector3d f = (pb - pa).cast<double>().cross((pc - pa).cast<double>());
    const Eigen::Vector3d n = (m_.normals[a] + m_.normals[b] + m_.normals[c]).cast<double>();
    if (f.dot(n) < 0.0) std::swap(b, c);
    m_.triangles.push_back({a, b, c});
    m_.parts.push_back(part);
  }

  // Two triangles per cell between consecutive rings (all rings the same size);
  // `periodic` closes each ring.
  void Grid(const std::vector<std::vector<std::uint32_t>>& rings, bool periodic, SurfacePart part) {
    for (size_t i = 0; i + 1 < rings.size(); ++i) {
      const auto& r0 = rings[i];
      const auto& r1 = rings[i + 1];
      const size_t n = r0.size();
      const size_t cells = periodic ? n : n - 1;
      for (size_t j = 0; j < cells; ++j) {
        const size_t k = (j + 1) % n;
        Triangle(r0[j], r0[k], r1[k], part);
        Triangle(r0[j], r1[k], r1[j], part);
      }
    }
  }

  // A flat disc at height y facing +y (up) or -y, radius r, n segments.
  void Disc(double r, double y, bool up, int n) {
    const Eigen::Vector3d normal(0, up ? 1 : -1, 0);
    const std::uint32_t centre = Vertex({0, y, 0}, normal);
    std::vector<std::uint32_t> ring(n);
    for (int j = 0; j < n; ++j) {
      double c, s;
      CosSin(j, n, &c, &s);
      ring[j] = Vertex({r * s, y, r * c}, normal);
    }
    for (int j = 0; j < n; ++j) {
      Triangle(centre, ring[j], ring[(j + 1) % n], up ? SurfacePart::kCapTop : SurfacePart::kCapBottom);
    }
  }

  // A flat rectangle: centre c, half-axes a and b, outward normal n.
  void Rect(const Eigen::Vector3d& c, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
            const Eigen::Vector3d& n, SurfacePart part) {
    const std::uint32_t v0 = Vertex(c - a - b, n);
    const std::uint32_t v1 = Vertex(c + a - b, n);
    const std::uint32_t v2 = Vertex(c + a + b, n);
    const std::uint32_t v3 = Vertex(c - a + b, n);
    Triangle(v0, v1, v2, part);
    Triangle(v0, v2, v3, part);
  }

 private:
  TessellatedMesh& m_;
};

// Latitude rings of a sphere of radius r centred at (0, y_offset, 0) for polar
// indices [i_begin, i_end] of m bands, n segments each.
void SphereRings(double r, double y_offset, int i_begin, int i_end, int m, int n, MeshBuilder* b,
                 std::vector<std::vector<std::uint32_t>>* rings) {
  for (int i = i_begin; i <= i_end; ++i) {
    double ct, st;
    PolarCosSin(i, m, &ct, &st);
    std::vector<std::uint32_t> ring(n);
    for (int j = 0; j < n; ++j) {
      double c, s;
      CosSin(j, n, &c, &s);
      const Eigen::Vector3d dir(st * s, ct, st * c);
      ring[j] = b->Vertex(r * dir + Eigen::Vector3d(0, y_offset, 0), dir);
    }
    rings->push_back(std::move(ring));
  }
}

}  // namespace

void TessellationOptions::Check() const {
  if (!std::isfinite(max_deviation) || !(max_deviation > 0.0)) {
    throw InputError("TessellationOptions", "max_deviation",
                     "a positive finite distance in metres, got " + std::to_string(max_deviation));
  }
  if (min_segments < 8 || min_segments > 65536) {
    throw InputError("TessellationOptions", "min_segments",
                     "an integer in [8, 65536], got " + std::to_string(min_segments));
  }
  if (max_segments < min_segments || max_segments > 65536) {
    throw InputError("TessellationOptions", "max_segments",
                     "an integer in [min_segments, 65536], got " + std::to_string(max_segments));
  }
}

int CircleSegments(double radius, double max_deviation, const TessellationOptions& options) {
  if (max_deviation >= radius) return ClampSegments(0, options);
  return ClampSegments(kPi / std::acos(1.0 - max_deviation / radius), options);
}

int SphereSegments(double radius, double max_deviation, const TessellationOptions& options) {
  if (max_deviation >= radius) return ClampSegments(0, options);
  return ClampSegments(kPi / std::asin(std::sqrt(max_deviation / radius)), options);
}

Eigen::AlignedBox3d PrimitiveLocalBounds(const Primitive& p) {
  using V = Eigen::Vector3d;
  switch (p.type) {
    case Primitive::Type::kBox:
      return {-p.half_extents, p.half_extents};
    case Primitive::Type::kQuad:
      return {V(-p.half_extents.x(), 0, -p.half_extents.z()), V(p.half_extents.x(), 0, p.half_extents.z())};
    case Primitive::Type::kCylinder:
      return {V(-p.radius, -p.half_height, -p.radius), V(p.radius, p.half_height, p.radius)};
    case Primitive::Type::kFrustum: {
      const double r = std::max(p.radius, p.radius_top);
      return {V(-r, -p.half_height, -r), V(r, p.half_height, r)};
    }
    case Primitive::Type::kSphere:
      return {V::Constant(-p.radius), V::Constant(p.radius)};
    case Primitive::Type::kTorus: {
      const double r = p.radius + p.minor_radius;
      return {V(-r, -p.minor_radius, -r), V(r, p.minor_radius, r)};
    }
    case Primitive::Type::kCapsule: {
      const double h = p.half_height + p.radius;
      return {V(-p.radius, -h, -p.radius), V(p.radius, h, p.radius)};
    }
    case Primitive::Type::kMesh: {
      Eigen::AlignedBox3d box;
      if (p.mesh) {
        for (const auto& v : p.mesh->positions) box.extend(v.cast<double>().cwiseProduct(p.mesh_scale));
      }
      return box;
    }
  }
  return {};
}

namespace {

using V = Eigen::Vector3d;

// A box: six rectangles, one per face.
void TessellateBox(const Primitive& p, MeshBuilder& b) {
  const V h = p.half_extents;
  b.Rect(V(h.x(), 0, 0), V(0, h.y(), 0), V(0, 0, h.z()), V::UnitX(), SurfacePart::kBoxPosX);
  b.Rect(V(-h.x(), 0, 0), V(0, h.y(), 0), V(0, 0, h.z()), -V::UnitX(), SurfacePart::kBoxNegX);
  b.Rect(V(0, h.y(), 0), V(h.x(), 0, 0), V(0, 0, h.z()), V::UnitY(), SurfacePart::kBoxPosY);
  b.Rect(V(0, -h.y(), 0), V(h.x(), 0, 0), V(0, 0, h.z()), -V::UnitY(), SurfacePart::kBoxNegY);
  b.Rect(V(0, 0, h.z()), V(h.x(), 0, 0), V(0, h.y(), 0), V::UnitZ(), SurfacePart::kBoxPosZ);
  b.Rect(V(0, 0, -h.z()), V(h.x(), 0, 0), V(0, h.y(), 0), -V::UnitZ(), SurfacePart::kBoxNegZ);
}

// A cylinder or frustum: the side as two rings of n segments, and the end discs.
void TessellateFrustum(const Primitive& p, const TessellationOptions& options, TessellatedMesh& mesh,
                       MeshBuilder& b) {
  const bool cyl = p.type == Primitive::Type::kCylinder;
  const double r0 = p.radius;
  const double r1 = cyl ? p.radius : p.radius_top;
  const double h = p.half_height;
  const int n = CircleSegments(std::max(r0, r1), options.max_deviation, options);
  mesh.segments = n;
  mesh.max_deviation = std::max(r0, r1) * (1.0 - std::cos(kPi / n));
  // Outward side normal in the (radial, y) plane: perpendicular to the slant.
  const double len = std::hypot(2.0 * h, r0 - r1);
  const double nr = 2.0 * h / len;
  const double ny = (r0 - r1) / len;
  std::vector<std::vector<std::uint32_t>> rings(2, std::vector<std::uint32_t>(n));
  for (int ring = 0; ring < 2; ++ring) {
    const double r = ring == 0 ? r0 : r1;
    const double y = ring == 0 ? -h : h;
    for (int j = 0; j < n; ++j) {
      double c, s;
      CosSin(j, n, &c, &s);
      // At an apex (r = 0) each vertex serves one triangle: give it the
      // normal at the middle of that triangle's angular span.
      double nc = c, ns = s;
      if (r == 0.0) {
        const double a = 2.0 * kPi * (j + (ring == 0 ? 0.5 : -0.5)) / n;
        nc = std::cos(a);
        ns = std::sin(a);
      }
      rings[ring][j] = b.Vertex(V(r * s, y, r * c), V(nr * ns, ny, nr * nc));
    }
  }
  b.Grid(rings, /*periodic=*/true, SurfacePart::kCurved);
  if (r0 > 0.0) b.Disc(r0, -h, /*up=*/false, n);
  if (r1 > 0.0) b.Disc(r1, h, /*up=*/true, n);
}

// A sphere, or a capsule (two hemispheres joined at their equators).
void TessellateSphere(const Primitive& p, const TessellationOptions& options, TessellatedMesh& mesh,
                      MeshBuilder& b) {
  const double r = p.radius;
  const int n = SphereSegments(r, options.max_deviation, options);
  const int m = n / 2;  // latitude bands (even, so the equator is a ring)
  mesh.segments = n;
  const double s = std::sin(kPi / n);
  mesh.max_deviation = r * s * s;
  std::vector<std::vector<std::uint32_t>> rings;
  if (p.type == Primitive::Type::kSphere) {
    SphereRings(r, 0.0, 0, m, m, n, &b, &rings);
  } else {
    SphereRings(r, p.half_height, 0, m / 2, m, n, &b, &rings);
    SphereRings(r, -p.half_height, m / 2, m, m, n, &b, &rings);
  }
  b.Grid(rings, /*periodic=*/true, SurfacePart::kCurved);
}

// A torus: nu rings of nv segments about the y axis.
void TessellateTorus(const Primitive& p, const TessellationOptions& options, TessellatedMesh& mesh,
                     MeshBuilder& b) {
  const double eps = options.max_deviation;
  const double big = p.radius;
  const double small = p.minor_radius;
  const int nu = CircleSegments(big + small, 0.5 * eps, options);
  const int nv = CircleSegments(small, 0.5 * eps, options);
  mesh.segments = nu;
  mesh.max_deviation = (big + small) * (1.0 - std::cos(kPi / nu)) + small * (1.0 - std::cos(kPi / nv));
  std::vector<std::vector<std::uint32_t>> rings;
  for (int i = 0; i <= nu; ++i) {
    if (i == nu) {
      rings.push_back(rings.front());
      break;
    }
    double cu, su;
    CosSin(i, nu, &cu, &su);
    std::vector<std::uint32_t> ring(nv);
    for (int j = 0; j < nv; ++j) {
      double cv, sv;
      CosSin(j, nv, &cv, &sv);
      const double rho = big + small * cv;
      ring[j] = b.Vertex(V(rho * su, small * sv, rho * cu), V(cv * su, sv, cv * cu));
    }
    rings.push_back(std::move(ring));
  }
  b.Grid(rings, /*periodic=*/true, SurfacePart::kCurved);
}

// A triangle mesh asset, scaled per axis (its own triangles, normals and uvs).
void CopyScaledMesh(const Primitive& p, TessellatedMesh& mesh) {
  const TriangleMesh& src = *p.mesh;
  const Eigen::Vector3f scale = p.mesh_scale.cast<float>();
  mesh.positions.reserve(src.positions.size());
  for (const auto& v : src.positions) mesh.positions.push_back(v.cwiseProduct(scale));
  if (!src.normals.empty()) {
    // Normals transform with the inverse transpose of the scale.
    mesh.normals.reserve(src.normals.size());
    for (const auto& nrm : src.normals) {
      const Eigen::Vector3d nd = nrm.cast<double>().cwiseQuotient(p.mesh_scale);
      const double len = nd.norm();
      mesh.normals.push_back(len > 0 ? (nd / len).cast<float>() : Eigen::Vector3f(0, 1, 0));
    }
  }
  mesh.uvs = src.uvs;
  mesh.triangles = src.triangles;
  mesh.parts.assign(src.triangles.size(), SurfacePart::kMesh);
}

}  // namespace

TessellatedMesh Tessellate(const Primitive& p, const TessellationOptions& options) {
  TessellatedMesh mesh;
  mesh.local_bounds = PrimitiveLocalBounds(p);
  MeshBuilder b(&mesh);
  switch (p.type) {
    case Primitive::Type::kBox:
      TessellateBox(p, b);
      break;
    case Primitive::Type::kQuad:
      b.Rect(V::Zero(), V(p.half_extents.x(), 0, 0), V(0, 0, p.half_extents.z()), V::UnitY(),
             SurfacePart::kCapTop);
      break;
    case Primitive::Type::kCylinder:
    case Primitive::Type::kFrustum:
      TessellateFrustum(p, options, mesh, b);
      break;
    case Primitive::Type::kSphere:
    case Primitive::Type::kCapsule:
      TessellateSphere(p, options, mesh, b);
      break;
    case Primitive::Type::kTorus:
      TessellateTorus(p, options, mesh, b);
      break;
    case Primitive::Type::kMesh:
      CopyScaledMesh(p, mesh);
      break;
  }
  return mesh;
}

}  // namespace cpsim::sim
