// Rigid transforms, named target_from_source (COLMAP convention):
//   x_target = rotation * x_source + translation.
// Composition reads right to left: cam_from_world * world_from_object = cam_from_object.
#pragma once

#include <string>

#include <Eigen/Geometry>

#include "pipeline/core/types.h"

namespace cpsim {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Vec3 translation = Vec3::Zero();

  Rigid3() = default;
  Rigid3(const Eigen::Quaterniond& r, const Vec3& t) : rotation(r.normalized()), translation(t) {}
  Rigid3(const Mat3& r, const Vec3& t);

  // Applies the transform to a point.
  Vec3 operator*(const Vec3& x_source) const { return rotation * x_source + translation; }
  // a_from_b * b_from_c = a_from_c.
  Rigid3 operator*(const Rigid3& b_from_c) const;

  Rigid3 Inverse() const;
  Mat3 RotationMatrix() const { return rotation.toRotationMatrix(); }
  // [R | t] as a 3x4 and as a homogeneous 4x4 matrix.
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;
  Mat4 ToMatrix4() const;
  // From a homogeneous matrix whose top-left 3x3 is a rotation (orthonormalised).
  static Rigid3 FromMatrix4(const Mat4& m);

  bool IsFinite() const;
  // "Rigid3(q_xyzw=[...], t=[...])".
  std::string ToString() const;
};

// Angle in radians of the rotation that takes a to b (in [0, pi]).
double RotationAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// Rotation about a unit axis, angle in radians, right-handed.
Eigen::Quaterniond AxisAngle(const Vec3& axis, double angle_rad);

// world_from_cam rotation of an OpenCV camera (x right, y down, z forward) whose
// optical axis is `forward` and whose image "up" (-y) is as close to `up` as possible.
// Columns are the camera axes expressed in the world frame.
Mat3 LookRotation(const Vec3& forward, const Vec3& up);

}  // namespace cpsim
