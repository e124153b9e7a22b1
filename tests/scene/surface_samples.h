// Test helper: dense parametric samples of a primitive's surface, in the object
// frame, computed from the primitive definitions of scene_instance.h directly
// (not from sim/scene/geometry.h), so that bounds and distances can be
// cross-checked against an independent computation.
#pragma once

#include <cmath>
#include <numbers>
#include <vector>

#include "pipeline/core/types.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim::testing {

inline std::vector<Vec3> SurfaceSamples(const Primitive& p, int n = 96) {
  constexpr double kPi = std::numbers::pi;
  std::vector<Vec3> local;
  auto grid = [&](auto f) {
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) local.push_back(f(static_cast<double>(i) / n, static_cast<double>(j) / n));
    }
  };
  // Surface of revolution about local y of the profile (rho(s), y(s)), s in [0, 1].
  auto revolve = [&](auto rho, auto y) {
    grid([&](double s, double t) {
      const double a = 2.0 * kPi * t;
      return Vec3(rho(s) * std::cos(a), y(s), rho(s) * std::sin(a));
    });
  };
  switch (p.type) {
    case Primitive::Type::kBox: {
      const Vec3 h = p.half_extents;
      for (int axis = 0; axis < 3; ++axis) {
        for (double sign : {-1.0, 1.0}) {
          grid([&](double s, double t) {
            Vec3 q;
            q[axis] = sign * h[axis];
            q[(axis + 1) % 3] = (2 * s - 1) * h[(axis + 1) % 3];
            q[(axis + 2) % 3] = (2 * t - 1) * h[(axis + 2) % 3];
            return q;
          });
        }
      }
      break;
    }
    case Primitive::Type::kSphere:
      grid([&](double s, double t) {
        const double th = kPi * s, ph = 2 * kPi * t;
        return Vec3(p.radius * std::sin(th) * std::cos(ph), p.radius * std::cos(th),
                    p.radius * std::sin(th) * std::sin(ph));
      });
      break;
    case Primitive::Type::kCylinder:
    case Primitive::Type::kFrustum: {
      const double r0 = p.radius, r1 = p.type == Primitive::Type::kCylinder ? p.radius : p.radius_top;
      const double hh = p.half_height;
      revolve([&](double s) { return r0 + (r1 - r0) * s; },
              [&](double s) { return -hh + 2 * hh * s; });                     // side
      revolve([&](double s) { return r0 * s; }, [&](double) { return -hh; });  // bottom cap
      revolve([&](double s) { return r1 * s; }, [&](double) { return hh; });   // top cap
      break;
    }
    case Primitive::Type::kCapsule: {
      const double r = p.radius, hh = p.half_height;
      revolve([&](double) { return r; }, [&](double s) { return -hh + 2 * hh * s; });
      revolve([&](double s) { return r * std::sin(0.5 * kPi * s); },
              [&](double s) { return hh + r * std::cos(0.5 * kPi * s); });
      revolve([&](double s) { return r * std::sin(0.5 * kPi * s); },
              [&](double s) { return -hh - r * std::cos(0.5 * kPi * s); });
      break;
    }
    case Primitive::Type::kTorus:
      grid([&](double s, double t) {
        const double u = 2 * kPi * s, v = 2 * kPi * t;
        const double rho = p.radius + p.minor_radius * std::cos(v);
        return Vec3(rho * std::cos(u), p.minor_radius * std::sin(v), rho * std::sin(u));
      });
      break;
    case Primitive::Type::kQuad:
      grid([&](double s, double t) {
        return Vec3((2 * s - 1) * p.half_extents.x(), 0.0, (2 * t - 1) * p.half_extents.z());
      });
      break;
    case Primitive::Type::kMesh:
      if (p.mesh) {
        for (const auto& tri : p.mesh->triangles) {
          for (auto idx : tri)
            local.push_back(p.mesh->positions[idx].cast<double>().cwiseProduct(p.mesh_scale));
        }
      }
      break;
  }
  std::vector<Vec3> out;
  out.reserve(local.size());
  for (const Vec3& q : local) out.push_back(p.object_from_primitive * q);
  return out;
}

}  // namespace cpsim::sim::testing
