#include "pipeline/core/frames.h"

namespace cpsim {

Mat3 CenterPoseAxisSwap() {
  Mat3 m;
  m << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  return m;
}

Vec3 GlFromCvPoint(const Vec3& p_cv) { return {p_cv.y(), p_cv.x(), -p_cv.z()}; }
Vec3 CvFromGlPoint(const Vec3& p_gl) { return {p_gl.y(), p_gl.x(), -p_gl.z()}; }

Rigid3 GlFromCvPose(const Rigid3& cam_from_object_cv) {
  const Mat3 m = CenterPoseAxisSwap();
  return Rigid3(Mat3(m * cam_from_object_cv.RotationMatrix()), GlFromCvPoint(cam_from_object_cv.translation));
}

Rigid3 CvFromGlPose(const Rigid3& cam_from_object_gl) {
  const Mat3 m = CenterPoseAxisSwap();
  return Rigid3(Mat3(m * cam_from_object_gl.RotationMatrix()), CvFromGlPoint(cam_from_object_gl.translation));
}

Mat4 CenterPoseProjectionMatrix(const Intrinsics& k, double near_m, double far_m) {
  // Derivation (docs/frames.md): with X_gl = (y, x, -z) and w = -z_gl = z,
  //   ndc_x = P00 y/z - P02  ->  v = (P00 H/2) y/z + (1 - P02) H/2 = fy y/z + cy
  //   ndc_y = P11 x/z - P12  ->  u = (P11 W/2) x/z + (1 - P12) W/2 = fx x/z + cx
  const double w = k.width;
  const double h = k.height;
  Mat4 p = Mat4::Zero();
  p(0, 0) = 2.0 * k.fy / h;
  p(0, 2) = 1.0 - 2.0 * k.cy / h;
  p(1, 1) = 2.0 * k.fx / w;
  p(1, 2) = 1.0 - 2.0 * k.cx / w;
  p(2, 2) = -(far_m + near_m) / (far_m - near_m);
  p(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  p(3, 2) = -1.0;
  return p;
}

Vec2 CenterPoseProject(const Mat4& projection, const Vec3& p_gl, int width, int height) {
  const Eigen::Vector4d p = projection * p_gl.homogeneous();
  const double ndc_x = p.x() / p.w();
  const double ndc_y = p.y() / p.w();
  return {(ndc_y + 1.0) / 2.0 * width, (ndc_x + 1.0) / 2.0 * height};
}

Intrinsics IntrinsicsFromCenterPoseProjection(const Mat4& p, int width, int height) {
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fy = p(0, 0) * height / 2.0;
  k.cy = (1.0 - p(0, 2)) * height / 2.0;
  k.fx = p(1, 1) * width / 2.0;
  k.cx = (1.0 - p(1, 2)) * width / 2.0;
  return k;
}

}  // namespace cpsim
