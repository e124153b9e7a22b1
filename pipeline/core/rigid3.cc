#include "pipeline/core/rigid3.h"

#include <cmath>
#include <sstream>

#include <Eigen/SVD>

#include "pipeline/core/error.h"

namespace cpsim {

Rigid3::Rigid3(const Mat3& r, const Vec3& t) : rotation(Eigen::Quaterniond(r).normalized()), translation(t) {}

Rigid3 Rigid3::operator*(const Rigid3& b_from_c) const {
  Rigid3 out;
  out.rotation = (rotation * b_from_c.rotation).normalized();
  out.translation = rotation * b_from_c.translation + translation;
  return out;
}

Rigid3 Rigid3::Inverse() const {
  Rigid3 out;
  out.rotation = rotation.conjugate();
  out.translation = -(out.rotation * translation);
  return out;
}

Eigen::Matrix<double, 3, 4> Rigid3::ToMatrix3x4() const {
  Eigen::Matrix<double, 3, 4> m;
  m.leftCols<3>() = RotationMatrix();
  m.col(3) = translation;
  return m;
}

Mat4 Rigid3::ToMatrix4() const {
  Mat4 m = Mat4::Identity();
  m.topRows<3>() = ToMatrix3x4();
  return m;
}

Rigid3 Rigid3::FromMatrix4(const Mat4& m) {
  // Orthonormalise the rotation block (nearest rotation in the Frobenius norm).
  Eigen::JacobiSVD<Mat3> svd(m.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Mat3 u = svd.matrixU();
    u.col(2) *= -1.0;
    r = u * svd.matrixV().transpose();
  }
  return Rigid3(r, m.block<3, 1>(0, 3));
}

bool Rigid3::IsFinite() const { return rotation.coeffs().allFinite() && translation.allFinite(); }

std::string Rigid3::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "Rigid3(q_xyzw=[" << rotation.x() << ", " << rotation.y() << ", " << rotation.z() << ", "
     << rotation.w() << "], t=[" << translation.x() << ", " << translation.y() << ", " << translation.z()
     << "])";
  return os.str();
}

double RotationAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // 2 acos(|a.b|) loses precision near 0; atan2 of the relative rotation's parts does not.
  const Eigen::Quaterniond rel = a.normalized().conjugate() * b.normalized();
  const double s = rel.vec().norm();
  return 2.0 * std::atan2(s, std::abs(rel.w()));
}

Eigen::Quaterniond AxisAngle(const Vec3& axis, double angle_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, axis.normalized()));
}

Mat3 LookRotation(const Vec3& forward, const Vec3& up) {
  const Vec3 z = forward.normalized();
  // OpenCV camera: x right, y down, z forward. x = z x up, y = z x x (points down).
  Vec3 x = z.cross(up);
  CPSIM_CHECK(x.norm() > 1e-12, "LookRotation: forward parallel to up");
  x.normalize();
  const Vec3 y = z.cross(x);
  Mat3 r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

}  // namespace cpsim
