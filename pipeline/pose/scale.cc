#include "pipeline/pose/scale.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"

namespace cpsim {

namespace {

ScaleResult Failure(const std::string& method, ScaleStatus status, const std::string& why) {
  ScaleResult r;
  r.status = status;
  r.factor = 1.0;
  r.method = method;
  r.message = why;
  return r;
}

ScaleResult Success(ScaleResult r, double factor) {
  if (!(std::isfinite(factor) && factor > 0.0 && factor <= kMaxScaleFactor)) {
    r.status = ScaleStatus::kOutOfRange;
    r.factor = 1.0;
    r.message = "the factor " + FormatNumber(factor) + " is not positive, finite and at most " +
                FormatNumber(kMaxScaleFactor);
    return r;
  }
  r.status = ScaleStatus::kOk;
  r.factor = factor;
  r.message = "ok";
  return r;
}

// Messages print their numbers with 9 significant digits (every float).
std::string Num(double v) { return FormatNumber(v, 9); }

ScaleResult PoseNotOk(const std::string& method, const PoseResult& pose) {
  return Failure(method, ScaleStatus::kPoseNotOk, "pose not ok (" + PoseStatusName(pose.status) + ")");
}

bool PoseUsable(const PoseResult& pose) {
  return pose.ok() && pose.cam_from_object.IsFinite() && pose.dims.allFinite() && pose.dims.y() > 0.0;
}

}  // namespace

ScaleResult ScaleFromHeight(const PoseResult& pose, double height_m) {
  const std::string method = "height";
  if (!PoseUsable(pose)) return PoseNotOk(method, pose);
  if (!(std::isfinite(height_m) && height_m > 0.0)) {
    return Failure(method, ScaleStatus::kInvalidInput,
                   "object height " + Num(height_m) + " m is not positive and finite");
  }
  ScaleResult r;
  r.method = method;
  return Success(r, height_m / pose.dims.y());
}

void PlaneScaleOptions::Check() const {
  if (!(min_ray_plane_cosine >= 0.0 && min_ray_plane_cosine < 1.0)) {
    throw InputError("PlaneScaleOptions", "key 'min_ray_plane_cosine'", "a cosine in [0, 1)");
  }
}

ScaleResult ScaleFromGroundPlane(const PoseResult& pose, const Plane& plane_cam,
                                 const PlaneScaleOptions& options) {
  options.Check();
  const std::string method = "plane";
  if (!PoseUsable(pose)) return PoseNotOk(method, pose);
  if (!plane_cam.point.allFinite() || !plane_cam.normal.allFinite() || !(plane_cam.normal.norm() > 0.0)) {
    return Failure(method, ScaleStatus::kInvalidInput, "plane point or normal not finite, or zero normal");
  }
  Vec3 n = plane_cam.normal.normalized();
  const Vec3& p = plane_cam.point;
  // Orient n from the plane towards the camera (origin): n . (0 - p) > 0.
  double pn = p.dot(n);
  if (!(std::abs(pn) >= 1e-12)) {
    return Failure(method, ScaleStatus::kDegenerate,
                   "the camera lies in the plane (distance " + Num(std::abs(pn)) + " m)");
  }
  if (pn > 0.0) {
    n = -n;
    pn = -pn;
  }
  std::array<std::pair<double, int>, kNumVertices> dots;
  for (int j = 0; j < kNumVertices; ++j) dots[j] = {pose.keypoints_cam[j + 1].dot(n), j};
  std::sort(dots.begin(), dots.end());
  ScaleResult r;
  r.method = method;
  double sum = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double vn = dots[k].first;
    const Vec3& v = pose.keypoints_cam[dots[k].second + 1];
    if (!(std::abs(vn) >= options.min_ray_plane_cosine * v.norm()) || vn == 0.0) {
      return Failure(method, ScaleStatus::kDegenerate,
                     "the ray to corner keypoint " + std::to_string(dots[k].second + 1) +
                         " is parallel to the plane (cosine " + Num(vn / v.norm()) + ")");
    }
    const double s = pn / vn;
    if (!(s > 0.0)) {
      return Failure(method, ScaleStatus::kDegenerate,
                     "the plane is behind the camera: the ray to corner keypoint " +
                         std::to_string(dots[k].second + 1) + " never reaches it (factor " + Num(s) + ")");
    }
    r.corner_factors.push_back(s);
    sum += s;
  }
  const auto [lo, hi] = std::minmax_element(r.corner_factors.begin(), r.corner_factors.end());
  r.corner_factor_spread = *hi / *lo;
  return Success(r, sum / 4.0);
}

namespace {

// The pixel range (inclusive, clipped to the image) holding the pixel centres
// inside the bounds of the 8 projected corners (the silhouette of a box in front
// of the camera is their convex hull); empty when c_lo > c_hi or r_lo > r_hi.
struct PixelRegion {
  double c_lo = 0.0, c_hi = 0.0, r_lo = 0.0, r_hi = 0.0;
};

PixelRegion BoxPixelRegion(const PoseResult& pose, int width, int height) {
  double x_min = std::numeric_limits<double>::infinity();
  double y_min = x_min;
  double x_max = -x_min;
  double y_max = -x_min;
  bool all_in_front = true;
  for (int i = 1; i < kNumKeypoints; ++i) all_in_front = all_in_front && pose.keypoints_cam[i].z() > 0.0;
  for (int i = 1; i < kNumKeypoints && all_in_front; ++i) {
    x_min = std::min(x_min, pose.keypoints_px[i].x());
    x_max = std::max(x_max, pose.keypoints_px[i].x());
    y_min = std::min(y_min, pose.keypoints_px[i].y());
    y_max = std::max(y_max, pose.keypoints_px[i].y());
  }
  const double w = width;
  const double h = height;
  if (!all_in_front) {
    // A corner behind the camera (poses solved with require_corners_in_front
    // off): its projection is meaningless, so test every pixel.
    x_min = 0.0;
    y_min = 0.0;
    x_max = w - 1.0;
    y_max = h - 1.0;
  }
  PixelRegion region;
  region.c_lo = std::max(0.0, std::ceil(x_min));
  region.c_hi = std::min(w - 1.0, std::floor(x_max));
  region.r_lo = std::max(0.0, std::ceil(y_min));
  region.r_hi = std::min(h - 1.0, std::floor(y_max));
  return region;
}

// Ray/box slab test in the object frame (box centred at the origin, half sizes
// `half`): true iff the ray origin + t dir (t > 0) enters the box from outside;
// *t_near is then the entry parameter.
bool RayEntersBox(const Vec3& origin, const Vec3& dir, const Vec3& half, double* t_near) {
  double near = -std::numeric_limits<double>::infinity();
  double far = std::numeric_limits<double>::infinity();
  bool miss = false;
  for (int a = 0; a < 3 && !miss; ++a) {
    if (std::abs(dir[a]) < 1e-300) {
      miss = std::abs(origin[a]) > half[a];
      continue;
    }
    double t1 = (-half[a] - origin[a]) / dir[a];
    double t2 = (half[a] - origin[a]) / dir[a];
    if (t1 > t2) std::swap(t1, t2);
    near = std::max(near, t1);
    far = std::min(far, t2);
    miss = near > far;
  }
  *t_near = near;
  return !miss && near > 0.0;  // a hit, and the camera outside the box
}

// The ratios measured depth / model front-surface depth over the region's
// (stride-sampled) pixels whose ray meets the model box and whose depth is
// valid; *support counts the pixels whose ray meets the box.
std::vector<double> DepthRatios(const PoseResult& pose, const Intrinsics& intrinsics,
                                const DepthImageView& depth, const PixelRegion& region, int stride,
                                long long* support) {
  // The ray through pixel (c, r) is x(t) = t (K^-1 [c, r, 1]) (camera frame, z
  // component 1), so t is the depth along the optical axis.
  const Mat3 r_t = pose.cam_from_object.RotationMatrix().transpose();
  const Vec3 origin = -(r_t * pose.cam_from_object.translation);
  const Vec3 half = 0.5 * pose.dims;
  std::vector<double> ratios;
  const auto first = [stride](double lo) {
    const long long v = static_cast<long long>(lo);
    return ((v + stride - 1) / stride) * stride;  // first multiple of stride >= lo (lo >= 0)
  };
  for (long long row = first(region.r_lo); row <= static_cast<long long>(region.r_hi); row += stride) {
    for (long long col = first(region.c_lo); col <= static_cast<long long>(region.c_hi); col += stride) {
      const Vec3 dir = r_t * intrinsics.Unproject(Vec2(static_cast<double>(col), static_cast<double>(row)));
      double t_near = 0.0;
      if (!RayEntersBox(origin, dir, half, &t_near)) continue;
      ++*support;
      const float d = depth.At(static_cast<int>(col), static_cast<int>(row));
      if (!(std::isfinite(d) && d > 0.0f)) continue;
      ratios.push_back(static_cast<double>(d) / t_near);
    }
  }
  return ratios;
}

}  // namespace

void DepthScaleOptions::Check() const {
  if (!(quantile >= 0.0 && quantile <= 1.0)) {
    throw InputError("DepthScaleOptions", "key 'quantile'", "a quantile in [0, 1]");
  }
  if (min_valid_pixels < 1) {
    throw InputError("DepthScaleOptions", "key 'min_valid_pixels'", "an integer >= 1");
  }
  if (stride < 1) throw InputError("DepthScaleOptions", "key 'stride'", "an integer >= 1");
  if (!(std::isfinite(inlier_band) && inlier_band > 0.0)) {
    throw InputError("DepthScaleOptions", "key 'inlier_band'", "a positive finite relative band");
  }
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0)) {
    throw InputError("DepthScaleOptions", "key 'min_inlier_fraction'", "a fraction in [0, 1]");
  }
}

ScaleResult ScaleFromDepth(const PoseResult& pose, const Intrinsics& intrinsics, const DepthImageView& depth,
                           const DepthScaleOptions& options) {
  options.Check();
  intrinsics.Check("ScaleFromDepth", "intrinsics");
  const std::string method = "depth";
  if (!PoseUsable(pose)) return PoseNotOk(method, pose);
  if (depth.data == nullptr || depth.width <= 0 || depth.height <= 0)
    return Failure(method, ScaleStatus::kNoDepth, "no depth image");
  if (depth.width != intrinsics.width || depth.height != intrinsics.height) {
    return Failure(method, ScaleStatus::kNoDepth,
                   "depth image " + std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                       " does not match the camera's " + std::to_string(intrinsics.width) + "x" +
                       std::to_string(intrinsics.height));
  }
  const PixelRegion region = BoxPixelRegion(pose, depth.width, depth.height);
  ScaleResult r;
  r.method = method;
  if (!(region.c_lo <= region.c_hi && region.r_lo <= region.r_hi))
    return Failure(method, ScaleStatus::kNoSupport, "the object's box covers no pixel of the image");
  std::vector<double> ratios =
      DepthRatios(pose, intrinsics, depth, region, options.stride, &r.support_pixels);
  r.valid_pixels = static_cast<long long>(ratios.size());
  if (r.support_pixels == 0)
    return Failure(method, ScaleStatus::kNoSupport, "the object's box covers no pixel of the image");
  if (r.valid_pixels < options.min_valid_pixels) {
    ScaleResult f =
        Failure(method, ScaleStatus::kNoSupport,
                std::to_string(r.valid_pixels) + " valid depth pixels on the object (of " +
                    std::to_string(r.support_pixels) + "), need " + std::to_string(options.min_valid_pixels));
    f.support_pixels = r.support_pixels;
    f.valid_pixels = r.valid_pixels;
    return f;
  }
  const size_t k = static_cast<size_t>(std::floor(options.quantile * static_cast<double>(ratios.size() - 1)));
  std::nth_element(ratios.begin(), ratios.begin() + static_cast<std::ptrdiff_t>(k), ratios.end());
  const double factor = ratios[k];
  for (double q : ratios) {
    if (std::abs(q / factor - 1.0) <= options.inlier_band) ++r.inlier_pixels;
  }
  const double inlier_fraction = static_cast<double>(r.inlier_pixels) / static_cast<double>(r.valid_pixels);
  if (inlier_fraction < options.min_inlier_fraction) {
    ScaleResult f =
        Failure(method, ScaleStatus::kDepthDisagrees,
                "only " + Num(inlier_fraction) + " of the depth pixels agree with the model (need " +
                    Num(options.min_inlier_fraction) + ")");
    f.support_pixels = r.support_pixels;
    f.valid_pixels = r.valid_pixels;
    f.inlier_pixels = r.inlier_pixels;
    return f;
  }
  return Success(r, factor);
}

std::string ScaleStatusName(ScaleStatus s) {
  switch (s) {
    case ScaleStatus::kOk:
      return "ok";
    case ScaleStatus::kNotRun:
      return "not_run";
    case ScaleStatus::kPoseNotOk:
      return "pose_not_ok";
    case ScaleStatus::kInvalidInput:
      return "invalid_input";
    case ScaleStatus::kDegenerate:
      return "degenerate";
    case ScaleStatus::kNoDepth:
      return "no_depth";
    case ScaleStatus::kNoSupport:
      return "no_support";
    case ScaleStatus::kDepthDisagrees:
      return "depth_disagrees";
    case ScaleStatus::kNoTarget:
      return "no_target";
    case ScaleStatus::kOutOfRange:
      return "out_of_range";
  }
  return "not_run";
}

std::string ScaleResult::ToString() const {
  return "ScaleResult(status=" + ScaleStatusName(status) + ", method=" + (method.empty() ? "none" : method) +
         ", factor=" + FormatNumber(factor, 9) + ", message='" + message + "')";
}

std::string ScaleMethodName(ScaleMethod m) {
  switch (m) {
    case ScaleMethod::kPlane:
      return "plane";
    case ScaleMethod::kHeight:
      return "height";
    case ScaleMethod::kDepth:
      return "depth";
    case ScaleMethod::kGroundTruth:
      return "gt";
    case ScaleMethod::kNone:
      return "none";
  }
  return "none";
}

ScaleMethod ParseScaleMethod(const std::string& name, const std::string& source) {
  for (ScaleMethod m : {ScaleMethod::kPlane, ScaleMethod::kHeight, ScaleMethod::kDepth,
                        ScaleMethod::kGroundTruth, ScaleMethod::kNone}) {
    if (ScaleMethodName(m) == name) return m;
  }
  throw InputError(source, "", "one of plane, height, depth, gt, none, got '" + name + "'");
}

std::string GtScaleModeName(GtScaleMode mode) {
  return mode == GtScaleMode::kHeight ? "gt_height" : "gt_centre_depth";
}

ScaleResult ScaleFromGroundTruth(const PoseResult& pose, const ObjectAnnotation& gt, GtScaleMode mode) {
  const std::string method = GtScaleModeName(mode);
  if (!PoseUsable(pose)) return PoseNotOk(method, pose);
  ScaleResult r;
  r.method = method;
  if (mode == GtScaleMode::kHeight) {
    const double hgt = gt.dims.y();
    if (!(std::isfinite(hgt) && hgt > 0.0)) {
      return Failure(method, ScaleStatus::kInvalidInput,
                     "ground-truth height " + Num(hgt) + " m is not positive and finite");
    }
    return Success(r, hgt / pose.dims.y());
  }
  const double z_gt = gt.cam_from_object.translation.z();
  const double z = pose.cam_from_object.translation.z();
  if (!(std::isfinite(z_gt) && z_gt > 0.0)) {
    return Failure(method, ScaleStatus::kInvalidInput,
                   "ground-truth centre depth " + Num(z_gt) + " m is not positive and finite");
  }
  if (!(std::isfinite(z) && z > 0.0)) {
    return Failure(method, ScaleStatus::kPoseNotOk,
                   "predicted centre depth " + Num(z) + " is not positive and finite");
  }
  return Success(r, z_gt / z);
}

PoseResult ApplyScale(const PoseResult& pose, double factor) {
  CPSIM_CHECK(std::isfinite(factor) && factor > 0.0, "ApplyScale: factor must be positive and finite");
  if (!pose.ok()) return pose;
  PoseResult out = pose;
  out.cam_from_object.translation *= factor;
  for (Vec3& k : out.keypoints_cam) k *= factor;
  out.dims *= factor;
  out.scale_factor *= factor;
  return out;
}

PoseResult ApplyScale(const PoseResult& pose, const ScaleResult& result) {
  if (!result.ok()) return pose;
  return ApplyScale(pose, result.factor);
}

}  // namespace cpsim
