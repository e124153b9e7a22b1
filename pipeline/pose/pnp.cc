#include "pipeline/pose/pnp.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"

namespace cpsim {

void PnpOptions::Check() const { points.Check("PnpOptions"); }

Mat3 RotationFromRotationVector(const Vec3& rvec) {
  const double theta = rvec.norm();
  // q = (cos(theta/2), sin(theta/2)/theta * r); sin(theta/2)/theta by its Taylor
  // series near 0 (error below 1e-33 for theta < 1e-8).
  const double k = theta < 1e-8 ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
  const Eigen::Quaterniond q(std::cos(0.5 * theta), k * rvec.x(), k * rvec.y(), k * rvec.z());
  return q.normalized().toRotationMatrix();
}

PoseRefinement RefinePoseLevenbergMarquardt(const std::vector<Vec3>& model_points,
                                            const std::vector<Vec2>& points_px, const Intrinsics& intrinsics,
                                            const Rigid3& initial, int max_iterations) {
  CPSIM_CHECK(model_points.size() == points_px.size(), "RefinePoseLevenbergMarquardt: size mismatch");
  PoseRefinement out;
  out.cam_from_object = initial;
  const size_t n = model_points.size();
  const double fx = intrinsics.fx;
  const double fy = intrinsics.fy;
  auto cost = [&](const Mat3& r, const Vec3& t, double* c) {
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const Vec3 x = r * model_points[i] + t;
      if (!(x.z() > 0.0)) return false;
      sum += (intrinsics.Project(x) - points_px[i]).squaredNorm();
    }
    *c = sum;
    return std::isfinite(sum);
  };
  Mat3 r = initial.RotationMatrix();
  Vec3 t = initial.translation;
  double c = 0.0;
  if (n == 0 || !initial.IsFinite() || !cost(r, t, &c)) return out;
  out.valid = true;
  out.initial_rms_px = std::sqrt(c / n);
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations && c > 0.0; ++it) {
    Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < n; ++i) {
      const Vec3 xr = r * model_points[i];
      const Vec3 x = xr + t;
      const double iz = 1.0 / x.z();
      const Vec2 res(fx * x.x() * iz + intrinsics.cx - points_px[i].x(),
                     fy * x.y() * iz + intrinsics.cy - points_px[i].y());
      Eigen::Matrix<double, 2, 3> jp;
      jp << fx * iz, 0.0, -fx * x.x() * iz * iz, 0.0, fy * iz, -fy * x.y() * iz * iz;
      // d x / d dw = -[xr]_x (left perturbation), d x / d dt = I.
      Mat3 skew;
      skew << 0.0, -xr.z(), xr.y(), xr.z(), 0.0, -xr.x(), -xr.y(), xr.x(), 0.0;
      Eigen::Matrix<double, 2, 6> j;
      j.leftCols<3>() = -jp * skew;
      j.rightCols<3>() = jp;
      h.noalias() += j.transpose() * j;
      g.noalias() += j.transpose() * res;
    }
    const double floor = 1e-12 * h.diagonal().maxCoeff();
    bool accepted = false;
    double step = 0.0;
    double decrease = 0.0;
    for (int tries = 0; tries < 12 && !accepted; ++tries) {
      Eigen::Matrix<double, 6, 6> a = h;
      for (int d = 0; d < 6; ++d) a(d, d) += lambda * std::max(h(d, d), floor);
      const Eigen::Matrix<double, 6, 1> delta = a.ldlt().solve(-g);
      if (!delta.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      const Mat3 r2 = RotationFromRotationVector(delta.head<3>()) * r;
      const Vec3 t2 = t + delta.tail<3>();
      double c2 = 0.0;
      if (cost(r2, t2, &c2) && c2 < c) {
        accepted = true;
        step = delta.norm();
        decrease = (c - c2) / c;
        r = r2;
        t = t2;
        c = c2;
        lambda = std::max(lambda * 0.1, 1e-12);
      } else {
        lambda *= 10.0;
      }
    }
    ++out.iterations;
    if (!accepted) break;
    out.improved = true;
    if (step < 1e-12 * (1.0 + t.norm()) || decrease < 1e-12) break;
  }
  out.cam_from_object = Rigid3(r, t);
  out.final_rms_px = std::sqrt(c / n);
  return out;
}

std::vector<int> ListVertexIndices(int num_points) {
  if (num_points < kNumVertices || num_points % kNumVertices != 0) {
    throw InputError("ListVertexIndices", "key 'num_points'",
                     "a positive multiple of 8, got " + std::to_string(num_points));
  }
  std::vector<int> v(num_points);
  const int per_vertex = num_points / kNumVertices;
  for (int i = 0; i < num_points; ++i) v[i] = i / per_vertex;
  return v;
}

std::vector<int> InterleavedVertexIndices(const std::array<bool, kNumVertices>& heatmap_valid) {
  std::vector<int> v;
  v.reserve(2 * kNumVertices);
  for (int j = 0; j < kNumVertices; ++j) {
    v.push_back(j);
    if (heatmap_valid[j]) v.push_back(j);
  }
  return v;
}

namespace {

// OpenCV's own planarity test in cvFindExtrinsicCameraParams2 (calibration.cpp):
// singular values W of the centred points' scatter, planar iff W[2]/W[1] < 1e-3.
bool IsPlanar(const std::vector<cv::Point3d>& pts) {
  Vec3 mean = Vec3::Zero();
  for (const auto& p : pts) mean += Vec3(p.x, p.y, p.z);
  mean /= static_cast<double>(pts.size());
  Mat3 s = Mat3::Zero();
  for (const auto& p : pts) {
    const Vec3 d = Vec3(p.x, p.y, p.z) - mean;
    s += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig(s, Eigen::EigenvaluesOnly);
  // Ascending eigenvalues: W[2] = smallest, W[1] = middle.
  return eig.eigenvalues()(0) < 1e-3 * eig.eigenvalues()(1);
}

std::string OneLine(const std::string& s) {
  std::string out;
  bool space = false;
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = !out.empty();
      continue;
    }
    if (space) out.push_back(' ');
    space = false;
    out.push_back(c);
  }
  return out;
}

std::string VecString(const Vec3& v) {
  std::ostringstream os;
  os.precision(9);
  os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return os.str();
}

// A candidate pose of the solver.
struct Candidate {
  Rigid3 pose;
  PoseMethod method;
};

// Runs OpenCV's solvers and collects their candidate poses (optionally
// LM-refined on all points); the first OpenCV error is kept for the message.
struct CandidateSolver {
  const cv::Matx33d& k;
  const std::vector<Vec3>& model_points;
  const std::vector<Vec2>& points_px;
  const Intrinsics& intrinsics;
  std::vector<Candidate> candidates;
  std::string first_error;

  void Solve(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img, int flag, PoseMethod m,
             bool refine) {
    try {
      std::vector<cv::Mat> rvecs;
      std::vector<cv::Mat> tvecs;
      const int count =
          cv::solvePnPGeneric(obj, img, k, cv::noArray(), rvecs, tvecs,
                              /*useExtrinsicGuess=*/false, static_cast<cv::SolvePnPMethod>(flag));
      for (int s = 0; s < count && s < static_cast<int>(rvecs.size()) && s < static_cast<int>(tvecs.size());
           ++s) {
        cv::Mat r;
        cv::Mat t;
        rvecs[s].convertTo(r, CV_64F);
        tvecs[s].convertTo(t, CV_64F);
        if (r.total() != 3 || t.total() != 3) continue;
        Candidate c{Rigid3(), m};
        Vec3 rv;
        Vec3 tv;
        for (int i = 0; i < 3; ++i) {
          rv[i] = r.at<double>(i);
          tv[i] = t.at<double>(i);
        }
        if (!rv.allFinite() || !tv.allFinite()) continue;
        c.pose = Rigid3(RotationFromRotationVector(rv), tv);
        if (refine) {
          // LM on all points (the AP3P candidates saw one point per vertex).
          const PoseRefinement ref =
              RefinePoseLevenbergMarquardt(model_points, points_px, intrinsics, c.pose);
          if (ref.valid) c.pose = ref.cam_from_object;
        }
        candidates.push_back(c);
      }
    } catch (const cv::Exception& e) {
      if (first_error.empty()) first_error = "OpenCV: " + OneLine(e.what());
    }
  }
};

// AP3P takes exactly 4 points: one per vertex (the mean of its observations).
void MeanPointPerVertex(const PreparedPoints& prep, const Keypoints3& model, std::vector<cv::Point3d>* obj4,
                        std::vector<cv::Point2d>* img4) {
  const int n = static_cast<int>(prep.points_px.size());
  for (int v = 0; v < kNumVertices; ++v) {
    Vec2 sum = Vec2::Zero();
    int cnt = 0;
    for (int i = 0; i < n; ++i) {
      if (prep.vertex_indices[i] != v) continue;
      sum += prep.points_px[i];
      ++cnt;
    }
    if (cnt == 0) continue;
    const Vec3& x = model[v + 1];
    obj4->emplace_back(x.x(), x.y(), x.z());
    img4->emplace_back(sum.x() / cnt, sum.y() / cnt);
  }
}

// The candidate with the lowest RMS reprojection error (every point in front
// of the camera), ties to the first.
size_t BestCandidate(const CandidateSolver& solver) {
  const std::vector<Candidate>& candidates = solver.candidates;
  const int n = static_cast<int>(solver.points_px.size());
  // Own RMS reprojection error of a candidate (infinite if a point is at z <= 0).
  auto rms = [&](const Candidate& c) {
    const Mat3 r = c.pose.RotationMatrix();
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      const Vec3 x = r * solver.model_points[i] + c.pose.translation;
      if (!(x.z() > 0.0)) return std::numeric_limits<double>::infinity();
      sum += (solver.intrinsics.Project(x) - solver.points_px[i]).squaredNorm();
    }
    return std::sqrt(sum / n);
  };
  size_t best = 0;
  if (candidates.size() > 1) {
    double best_rms = std::numeric_limits<double>::infinity();
    for (size_t c = 0; c < candidates.size(); ++c) {
      const double e = rms(candidates[c]);
      if (e < best_rms) {
        best = c;
        best_rms = e;
      }
    }
  }
  return best;
}

}  // namespace

PoseResult SolvePnp(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                    const Vec3& relative_dims, const Intrinsics& intrinsics, const PnpOptions& options,
                    const std::string& category) {
  options.Check();
  intrinsics.Check("SolvePnp", "intrinsics");
  if (options.reference_post_checks && category.empty()) {
    throw InputError("SolvePnp", "key 'category'", "a category name when reference_post_checks is set");
  }
  const PreparedPoints prep = PreparePoints(points_px, vertex_indices, options.points, 4, 4, "SolvePnp");
  if (!prep.ok) return prep.failure;
  const int n = static_cast<int>(prep.points_px.size());

  if (!(relative_dims.allFinite() && (relative_dims.array() > 0.0).all())) {
    return PoseFailure(PoseStatus::kSolverFailed,
                       "relative dims " + VecString(relative_dims) + " are not positive and finite",
                       PoseMethod::kNone, n);
  }
  const Vec3 dims = relative_dims / relative_dims.y();
  if (!(dims.allFinite() && (dims.array() > 0.0).all())) {
    return PoseFailure(PoseStatus::kSolverFailed,
                       "relative dims " + VecString(relative_dims) + " overflow after dividing by y",
                       PoseMethod::kNone, n);
  }
  const Keypoints3 model = CuboidKeypoints(dims);
  std::vector<Vec3> model_points;
  std::vector<cv::Point3d> object_points;
  std::vector<cv::Point2d> image_points;
  model_points.reserve(n);
  object_points.reserve(n);
  image_points.reserve(n);
  for (int i = 0; i < n; ++i) {
    const Vec3& x = model[prep.vertex_indices[i] + 1];
    model_points.push_back(x);
    object_points.emplace_back(x.x(), x.y(), x.z());
    image_points.emplace_back(prep.points_px[i].x(), prep.points_px[i].y());
  }
  const bool planar = IsPlanar(object_points);
  const bool few = prep.distinct_vertices < 6 && !(planar && options.planar_uses_iterative);
  const cv::Matx33d k(intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 1.0);

  // Candidate poses; with several, the lowest RMS reprojection error wins.
  CandidateSolver solver{k, model_points, prep.points_px, intrinsics, {}, {}};
  if (!few) {
    solver.Solve(object_points, image_points, cv::SOLVEPNP_ITERATIVE, PoseMethod::kIterative, false);
  } else if (options.few_points == FewPointsSolver::kReferenceEpnp) {
    solver.Solve(object_points, image_points, cv::SOLVEPNP_EPNP, PoseMethod::kEpnp, false);
  } else {
    solver.Solve(object_points, image_points, cv::SOLVEPNP_EPNP, PoseMethod::kEpnp, true);
    if (prep.distinct_vertices == 4) {
      std::vector<cv::Point3d> obj4;
      std::vector<cv::Point2d> img4;
      MeanPointPerVertex(prep, model, &obj4, &img4);
      solver.Solve(obj4, img4, cv::SOLVEPNP_AP3P, PoseMethod::kAp3p, true);
    }
  }
  if (solver.candidates.empty()) {
    return PoseFailure(PoseStatus::kSolverFailed,
                       solver.first_error.empty() ? "OpenCV returned no solution" : solver.first_error,
                       few ? PoseMethod::kEpnp : PoseMethod::kIterative, n);
  }
  const size_t best = BestCandidate(solver);
  const PoseMethod method = solver.candidates[best].method;

  PoseResult result;
  result.method = method;
  result.num_points = n;
  result.cam_from_object = solver.candidates[best].pose;
  result.dims = dims;
  FinishPoseResult(intrinsics, prep.points_px, prep.vertex_indices, options.require_corners_in_front,
                   &result);
  if (result.ok() && options.reference_post_checks) {
    const PostCheckResult check = ReferencePostCheck(result, intrinsics, category);
    if (!check.ok()) return PoseFailure(PoseStatus::kPostCheck, check.message, method, n);
  }
  return result;
}

int ReferencePostCheckThreshold(const std::string& category) {
  if (category == "book" || category == "chair" || category == "cereal_box") return 6;
  if (category == "camera" || category == "bottle" || category == "cup") return 3;
  return 0;
}

std::string PostCheckStatusName(PostCheckStatus s) {
  switch (s) {
    case PostCheckStatus::kOk:
      return "ok";
    case PostCheckStatus::kTooManyOutside:
      return "too_many_outside";
    case PostCheckStatus::kCentreOutside:
      return "centre_outside";
  }
  return "?";
}

std::string PostCheckResult::ToString() const { return PostCheckStatusName(status) + ": " + message; }

PostCheckResult ReferencePostCheck(const Vec2& reference_center_px,
                                   const std::array<Vec2, kNumVertices>& corners_px, int width, int height,
                                   const std::string& category) {
  CPSIM_CHECK(width > 0 && height > 0, "ReferencePostCheck: non-positive image size");
  PostCheckResult r;
  r.outside_threshold = ReferencePostCheckThreshold(category);
  auto normalised = [&](const Vec2& p) { return Vec2(p.x() / width, p.y() / height); };
  auto outside = [](const Vec2& q) {
    return !(q.x() >= 0.0 && q.x() <= 1.0 && q.y() >= 0.0 && q.y() <= 1.0);
  };
  const Vec2 c = normalised(reference_center_px);
  r.num_outside = outside(c) ? 1 : 0;
  for (const Vec2& p : corners_px) r.num_outside += outside(normalised(p)) ? 1 : 0;
  r.center_inside = c.x() > 0.0 && c.x() < 1.0 && c.y() > 0.0 && c.y() < 1.0;
  std::ostringstream os;
  if (r.outside_threshold > 0 && r.num_outside >= r.outside_threshold) {
    os << "post-check: " << r.num_outside << " of 9 reprojected points outside the image (reject at "
       << r.outside_threshold << " for " << category << ")";
    r.status = PostCheckStatus::kTooManyOutside;
  } else if (!r.center_inside) {
    os.precision(6);
    os << "post-check: reprojected centre (" << c.x() << ", " << c.y() << ") outside (0, 1)^2";
    r.status = PostCheckStatus::kCentreOutside;
  } else {
    os << "ok";
  }
  r.message = os.str();
  return r;
}

PostCheckResult ReferencePostCheck(const PoseResult& pose, const Intrinsics& intrinsics,
                                   const std::string& category) {
  std::array<Vec2, kNumVertices> corners;
  for (int j = 0; j < kNumVertices; ++j) corners[j] = pose.keypoints_px[j + 1];
  return ReferencePostCheck(pose.reference_center_px, corners, intrinsics.width, intrinsics.height, category);
}

}  // namespace cpsim
