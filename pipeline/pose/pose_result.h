// The outcome of pose estimation for one detection (PnP or keypoint lifting),
// shared by every stage of pipeline/pose (docs/pose.md).
//
// Frames and units: cam_from_object maps the Objectron object (cuboid) frame
// (docs/reference.md#keypoint-order: +y up, +z front, centre at the origin) into the OpenCV camera frame
// (x right, y down, z forward). Lengths are in "model units" times scale_factor:
// before scale recovery the model is the unit-HEIGHT cuboid (dims = relative dims
// (x/y, 1, z/y), scale_factor = 1); ApplyScale (scale.h) multiplies translation,
// 3D keypoints and dims by a factor (metres per model unit after a successful
// scale recovery). Image quantities are pixels with the convention of
// pipeline/core/camera.h (centre of pixel (0, 0) at coordinate (0, 0)).
#pragma once

#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/prediction.h"
#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

// Which algorithm produced a pose.
enum class PoseMethod {
  kNone,       // nothing ran (failure before the solver)
  kIterative,  // OpenCV SOLVEPNP_ITERATIVE (DLT or homography init + Levenberg-Marquardt)
  kEpnp,       // OpenCV SOLVEPNP_EPNP (fewer than 6 distinct non-coplanar vertices), LM-refined by default
  kAp3p,       // OpenCV SOLVEPNP_AP3P + LM: won over EPnP on 4 distinct vertices (pnp.h)
  kLifting,    // EPnP with 4 fixed control points, no dims (lifting.h)
};
// "none", "iterative", "epnp", "ap3p", "lifting".
std::string PoseMethodName(PoseMethod m);

// The largest |coordinate| a solved pose may have: its 3D keypoints (model
// units or metres) and their projections (pixels). The bounds of the prediction
// format (docs/formats.md, Predictions), so that every pose cpsim writes reads back.
inline constexpr double kMaxPoseCoordinate = 1e6;
inline constexpr double kMaxPoseCoordinatePx = 1e15;

struct PoseResult {
  PoseStatus status = PoseStatus::kNotRun;
  // "ok", or one line saying why not (which point, which check, which value).
  std::string message = "not run";
  PoseMethod method = PoseMethod::kNone;
  // Points given to the solver (after dropping kInvalidKeypoint sentinels).
  int num_points = 0;
  // Object (cuboid) frame -> OpenCV camera frame. Identity on failure.
  Rigid3 cam_from_object;
  // Box dims (x, y, z) in the same units as the translation: the relative dims
  // (x/y, 1, z/y) of the model times scale_factor.
  Vec3 dims = Vec3::Ones();
  // Factor applied by ApplyScale so far (1 = unit-height model units).
  double scale_factor = 1.0;
  // The 9 keypoints (0 = box centre, 1..8 corners, Objectron order) in the camera frame.
  Keypoints3 keypoints_cam = ZeroKeypoints3();
  // Their projections, pixels; keypoint 0 is the projection of the 3D box centre.
  Keypoints2 keypoints_px = ZeroKeypoints2();
  // CenterPose's 2D "centre": the mean of the 8 projected corners (docs/reference.md#pnp). It
  // differs from keypoints_px[0] under perspective; the reference post-checks use it.
  Vec2 reference_center_px = Vec2::Zero();
  // sqrt(mean_i |project(vertex(i)) - p_i|^2) over the solver's points, pixels
  // (Euclidean per point; note OpenCV's own figure divides by 2N, not N).
  double rms_reprojection_error_px = 0.0;
  // max_i |project(vertex(i)) - p_i| over the solver's points, pixels.
  double max_reprojection_error_px = 0.0;

  bool ok() const { return status == PoseStatus::kOk; }
  // One line: status, method, points, pose, dims, RMS error, message.
  std::string ToString() const;
};

// True iff the pose's 3D keypoints and dims are within +-kMaxPoseCoordinate and
// its projections and RMS reprojection error within +-kMaxPoseCoordinatePx:
// what the prediction format can hold (docs/formats.md, Predictions).
bool PoseWithinBounds(const PoseResult& pose);

// Sanity limits on the 2D points given to PnP or lifting (degenerate input gives
// a failure status, never NaN and never a throw).
struct PointSanityOptions {
  // A point with |x| or |y| above this (pixels) fails the solve ("huge input").
  double max_abs_coordinate_px = 1e6;
  // The points fail as "coincident" if their RMS distance to their centroid is below this (pixels).
  double min_spread_px = 1e-3;
  // The points fail as "collinear" if the ratio of the minor to the major standard
  // deviation of their 2D scatter is below this (a cuboid's corners never project
  // onto one line from a finite camera position).
  double collinearity_tolerance = 1e-6;

  // Throws InputError naming the violated field ("<owner>.points.<field>").
  void Check(const std::string& owner) const;
};

// The points a solver works on, after validation.
struct PreparedPoints {
  std::vector<Vec2> points_px;      // finite, without kInvalidKeypoint sentinels
  std::vector<int> vertex_indices;  // 0..7, one per point
  int distinct_vertices = 0;        // number of different vertex indices
  bool ok = false;                  // false: `failure` says why
  PoseResult failure;               // status kTooFewPoints or kSolverFailed when !ok
};

// Validates and filters solver input, in this order:
//   1. points_px.size() != vertex_indices.size(), or a vertex index outside 0..7:
//      InputError("<caller>", "vertex_indices[i]", ...) (a caller bug, not data);
//   2. points with a coordinate equal to kInvalidKeypoint (-10000, docs/reference.md, Decoding rule 7)
//      are dropped (the decoder's "missing" marker);
//   3. a non-finite coordinate, or |coordinate| > max_abs_coordinate_px: kSolverFailed;
//   4. fewer than `min_points` points or fewer than `min_distinct_vertices`
//      different vertices: kTooFewPoints;
//   5. coincident or collinear points (see PointSanityOptions): kSolverFailed.
PreparedPoints PreparePoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                             const PointSanityOptions& options, int min_points, int min_distinct_vertices,
                             const std::string& caller);

// A failed result with the given status and message (every pose field at its default).
PoseResult PoseFailure(PoseStatus status, std::string message, PoseMethod method = PoseMethod::kNone,
                       int num_points = 0);

// Fills keypoints_cam, keypoints_px, reference_center_px and the reprojection
// errors of `result` from result.cam_from_object and result.dims, against the
// observed points (points_px[i] observes corner vertex_indices[i]). Sets
// status kOk and message "ok" unless a check fails:
//   - t_z <= 0 (box centre not in front of the camera): kBehindCamera;
//   - require_corners_in_front and some corner has z <= 0: kBehindCamera (its
//     projection would be a mirrored, meaningless pixel);
//   - any non-finite output: kSolverFailed.
// On failure the pose fields are reset to their defaults (never NaN).
void FinishPoseResult(const Intrinsics& intrinsics, const std::vector<Vec2>& points_px,
                      const std::vector<int>& vertex_indices, bool require_corners_in_front,
                      PoseResult* result);

}  // namespace cpsim
