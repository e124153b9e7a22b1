// Basic value types shared by every module.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>

namespace cpsim {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

// Objectron keypoints: index 0 is the box centre, 1..8 the corners (docs/reference.md#keypoint-order).
inline constexpr int kNumKeypoints = 9;
// Cuboid corners ("vertices" j = 0..7, keypoint i = j + 1).
inline constexpr int kNumVertices = 8;

using Keypoints3 = std::array<Vec3, kNumKeypoints>;
using Keypoints2 = std::array<Vec2, kNumKeypoints>;

// Eigen's default constructors leave values uninitialised; these do not.
template <typename V, size_t N>
std::array<V, N> ZeroArray() {
  std::array<V, N> a;
  a.fill(V::Zero());
  return a;
}
inline Keypoints3 ZeroKeypoints3() { return ZeroArray<Vec3, kNumKeypoints>(); }
inline Keypoints2 ZeroKeypoints2() { return ZeroArray<Vec2, kNumKeypoints>(); }

// Axis-aligned 2D box in pixels (or grid cells, as the owner states), inclusive
// of its corner coordinates: [x_min, x_max] x [y_min, y_max].
struct Box2 {
  double x_min = 0.0;
  double y_min = 0.0;
  double x_max = 0.0;
  double y_max = 0.0;

  double Width() const { return x_max - x_min; }
  double Height() const { return y_max - y_min; }
  Vec2 Center() const { return {0.5 * (x_min + x_max), 0.5 * (y_min + y_max)}; }
  bool Empty() const { return !(x_max > x_min && y_max > y_min); }
  std::string ToString() const;
};

// A plane through `point` with unit `normal` (frame stated by the owner).
struct Plane {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::UnitY();
  // Signed distance of x from the plane along the normal.
  double SignedDistance(const Vec3& x) const { return normal.dot(x - point); }
};

// True iff every coefficient is finite (no NaN, no Inf).
template <typename Derived>
bool AllFinite(const Eigen::MatrixBase<Derived>& m) {
  return m.allFinite();
}

}  // namespace cpsim
