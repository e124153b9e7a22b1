#include "pipeline/pose/pose_result.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"

namespace cpsim {

std::string PoseMethodName(PoseMethod m) {
  switch (m) {
    case PoseMethod::kNone:
      return "none";
    case PoseMethod::kIterative:
      return "iterative";
    case PoseMethod::kEpnp:
      return "epnp";
    case PoseMethod::kAp3p:
      return "ap3p";
    case PoseMethod::kLifting:
      return "lifting";
  }
  return "none";
}

std::string PoseResult::ToString() const {
  std::ostringstream os;
  os.precision(9);
  os << "PoseResult(status=" << PoseStatusName(status) << ", method=" << PoseMethodName(method)
     << ", points=" << num_points << ", " << cam_from_object.ToString() << ", dims=[" << dims.x() << ", "
     << dims.y() << ", " << dims.z() << "], scale_factor=" << scale_factor
     << ", rms_px=" << rms_reprojection_error_px << ", message='" << message << "')";
  return os.str();
}

PoseResult PoseFailure(PoseStatus status, std::string message, PoseMethod method, int num_points) {
  PoseResult r;
  r.status = status;
  r.message = std::move(message);
  r.method = method;
  r.num_points = num_points;
  return r;
}

void PointSanityOptions::Check(const std::string& owner) const {
  const std::string src = owner;
  if (!(std::isfinite(max_abs_coordinate_px) && max_abs_coordinate_px > 0.0)) {
    throw InputError(src, "key 'points.max_abs_coordinate_px'", "a positive finite number of pixels");
  }
  if (!(std::isfinite(min_spread_px) && min_spread_px >= 0.0)) {
    throw InputError(src, "key 'points.min_spread_px'", "a non-negative finite number of pixels");
  }
  if (!(collinearity_tolerance >= 0.0 && collinearity_tolerance < 1.0)) {
    throw InputError(src, "key 'points.collinearity_tolerance'", "a ratio in [0, 1)");
  }
}

namespace {

std::string PointString(const Vec2& p) {
  std::ostringstream os;
  os.precision(9);
  os << "(" << p.x() << ", " << p.y() << ")";
  return os.str();
}

}  // namespace

PreparedPoints PreparePoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                             const PointSanityOptions& options, int min_points, int min_distinct_vertices,
                             const std::string& caller) {
  if (points_px.size() != vertex_indices.size()) {
    throw InputError(caller, "key 'vertex_indices'",
                     "one vertex index per point, got " + std::to_string(vertex_indices.size()) + " for " +
                         std::to_string(points_px.size()) + " points");
  }
  for (size_t i = 0; i < vertex_indices.size(); ++i) {
    if (vertex_indices[i] < 0 || vertex_indices[i] >= kNumVertices) {
      throw InputError(caller, "key 'vertex_indices[" + std::to_string(i) + "]'",
                       "a vertex index in 0..7, got " + std::to_string(vertex_indices[i]));
    }
  }
  PreparedPoints out;
  auto fail = [&](PoseStatus s, const std::string& why) {
    out.ok = false;
    out.failure = PoseFailure(s, why, PoseMethod::kNone, static_cast<int>(out.points_px.size()));
    return out;
  };
  for (size_t i = 0; i < points_px.size(); ++i) {
    const Vec2& p = points_px[i];
    if (p.x() == kInvalidKeypoint || p.y() == kInvalidKeypoint) continue;
    if (!p.allFinite())
      return fail(PoseStatus::kSolverFailed, "point " + std::to_string(i) + " is not finite");
    if (std::abs(p.x()) > options.max_abs_coordinate_px || std::abs(p.y()) > options.max_abs_coordinate_px) {
      return fail(PoseStatus::kSolverFailed, "point " + std::to_string(i) + " " + PointString(p) +
                                                 " is beyond the coordinate limit of " +
                                                 PointString(Vec2::Constant(options.max_abs_coordinate_px)));
    }
    out.points_px.push_back(p);
    out.vertex_indices.push_back(vertex_indices[i]);
  }
  unsigned seen = 0;
  for (int v : out.vertex_indices) seen |= 1u << v;
  out.distinct_vertices = std::popcount(seen);
  const int n = static_cast<int>(out.points_px.size());
  if (n < min_points) {
    return fail(PoseStatus::kTooFewPoints,
                std::to_string(n) + " valid points, need at least " + std::to_string(min_points));
  }
  if (out.distinct_vertices < min_distinct_vertices) {
    return fail(PoseStatus::kTooFewPoints, std::to_string(out.distinct_vertices) +
                                               " distinct vertices, need at least " +
                                               std::to_string(min_distinct_vertices));
  }
  // 2D scatter of the points (centred for conditioning).
  Vec2 mean = Vec2::Zero();
  for (const Vec2& p : out.points_px) mean += p;
  mean /= n;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const Vec2& p : out.points_px) cov += (p - mean) * (p - mean).transpose();
  cov /= n;
  const double spread = std::sqrt(cov.trace());
  if (!(spread >= options.min_spread_px) || spread == 0.0) {
    return fail(PoseStatus::kSolverFailed,
                "image points coincide (RMS spread " + std::to_string(spread) + " px)");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov, Eigen::EigenvaluesOnly);
  const double minor = std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
  const double major = std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
  if (!(minor > options.collinearity_tolerance * major)) {
    return fail(PoseStatus::kSolverFailed,
                "image points are collinear (minor/major spread " + std::to_string(minor / major) + ")");
  }
  out.ok = true;
  return out;
}

bool PoseWithinBounds(const PoseResult& pose) {
  double max_3d = pose.dims.cwiseAbs().maxCoeff();
  double max_2d = pose.rms_reprojection_error_px;
  for (int i = 0; i < kNumKeypoints; ++i) {
    max_3d = std::max(max_3d, pose.keypoints_cam[i].cwiseAbs().maxCoeff());
    max_2d = std::max(max_2d, pose.keypoints_px[i].cwiseAbs().maxCoeff());
  }
  return max_3d <= kMaxPoseCoordinate && max_2d <= kMaxPoseCoordinatePx && pose.cam_from_object.IsFinite();
}

void FinishPoseResult(const Intrinsics& intrinsics, const std::vector<Vec2>& points_px,
                      const std::vector<int>& vertex_indices, bool require_corners_in_front,
                      PoseResult* result) {
  CPSIM_CHECK(result != nullptr, "FinishPoseResult: null result");
  CPSIM_CHECK(points_px.size() == vertex_indices.size(), "FinishPoseResult: size mismatch");
  auto fail = [&](PoseStatus s, const std::string& why) {
    *result = PoseFailure(s, why, result->method, result->num_points);
  };
  if (!result->cam_from_object.IsFinite() || !result->dims.allFinite()) {
    fail(PoseStatus::kSolverFailed, "the solver returned a non-finite pose");
    return;
  }
  const Box3 box{result->cam_from_object, result->dims};
  result->keypoints_cam = box.Keypoints();
  if (!(result->keypoints_cam[0].z() > 0.0)) {
    std::ostringstream os;
    os << "box centre behind the camera (t_z = " << result->keypoints_cam[0].z() << ")";
    fail(PoseStatus::kBehindCamera, os.str());
    return;
  }
  for (int i = 1; i < kNumKeypoints; ++i) {
    if (!(result->keypoints_cam[i].z() > 0.0) && require_corners_in_front) {
      std::ostringstream os;
      os << "corner keypoint " << i << " behind the camera (z = " << result->keypoints_cam[i].z() << ")";
      fail(PoseStatus::kBehindCamera, os.str());
      return;
    }
  }
  result->keypoints_px = ProjectKeypoints(intrinsics, result->keypoints_cam);
  Vec2 centre = Vec2::Zero();
  for (int i = 1; i < kNumKeypoints; ++i) centre += result->keypoints_px[i];
  result->reference_center_px = centre / kNumVertices;
  double sum_sq = 0.0;
  double max_err = 0.0;
  for (size_t i = 0; i < points_px.size(); ++i) {
    const double e = (result->keypoints_px[vertex_indices[i] + 1] - points_px[i]).norm();
    sum_sq += e * e;
    max_err = std::max(max_err, e);
  }
  result->rms_reprojection_error_px = points_px.empty() ? 0.0 : std::sqrt(sum_sq / points_px.size());
  result->max_reprojection_error_px = max_err;
  bool finite = std::isfinite(result->rms_reprojection_error_px) && std::isfinite(max_err) &&
                result->reference_center_px.allFinite();
  for (int i = 0; i < kNumKeypoints; ++i) {
    finite = finite && result->keypoints_cam[i].allFinite() && result->keypoints_px[i].allFinite();
  }
  if (!finite) {
    fail(PoseStatus::kSolverFailed, "non-finite keypoints or reprojection error");
    return;
  }
  // A pose the prediction format cannot hold is a failed solve, not output.
  if (!PoseWithinBounds(*result)) {
    fail(PoseStatus::kSolverFailed, "the solution is out of range (beyond +-1e6 units or +-1e15 px)");
    return;
  }
  result->status = PoseStatus::kOk;
  result->message = "ok";
}

}  // namespace cpsim
