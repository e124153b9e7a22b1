// Perspective-n-Point for a cuboid of known relative dims (docs/reference.md#pnp; CenterPose,
// Lin et al. ICRA 2022, Sec. III-C), and CenterPose's reference post-checks.
//
// Model: the unit-HEIGHT cuboid with dims relative_dims / relative_dims.y(), in
// Objectron order (core CuboidKeypoints); point i of the input observes corner
// vertex vertex_indices[i] (keypoint vertex + 1). The caller gives explicit vertex
// indices; for the decoder's lists they follow the reference's rule "list index i observes
// vertex floor(i / (N/8))" (8 displacement points: vertex i; the interleaved
// 16-point list [d0, h0, d1, h1, ...]: vertex i/2).
//
// Solver choice (docs/pose.md, "PnP"):
//   - fewer than 4 points, or fewer than 4 distinct vertices: kTooFewPoints;
//   - otherwise OpenCV solvePnPGeneric with zero distortion and no extrinsic guess,
//     SOLVEPNP_ITERATIVE (Levenberg-Marquardt), EXCEPT when there are fewer than 6
//     distinct vertices that are not coplanar: the "few points" branch below.
//     Why: ITERATIVE needs an initial pose when none is given. For non-coplanar
//     3D points OpenCV 4.6 computes it by DLT (the 3x4 projection matrix has 11
//     degrees of freedom, 2 equations per point), which refuses fewer than 6 points
//     (cv::Exception "DLT algorithm needs at least 6 points"); for coplanar points
//     (the centred scatter's smallest/middle eigenvalue < 1e-3) it uses a
//     homography, which needs only 4, and then runs LM. EPnP (Lepetit et al.,
//     IJCV 2009) expresses the points in 4 control points and works from 4 points,
//     hence the reference's rule "EPnP when fewer than 6 points" (docs/reference.md#pnp).
//     cpsim counts DISTINCT vertices (the DLT is rank-deficient on repeated 3D
//     points; for the reference's lists the two counts agree), and keeps coplanar
//     sets (4 corners of a face or of a diagonal plane) on ITERATIVE because EPnP
//     returns wrong poses there (median 43 px RMS on exact input, tests/pose).
//   - few-points branch (PnpOptions::few_points):
//       kReferenceEpnp: plain SOLVEPNP_EPNP, as the reference. OpenCV 4.6's EPnP is
//         poor with exactly 4 points (8 equations for 12 control-point coordinates
//         leave a 4-dimensional null space; OpenCV's closed-form step covers
//         dimensions 1-3 and leaves the rest to a short Gauss-Newton): on 3000
//         exact random 4-point cases 79% have a translation error above 1e-6
//         relative, 9% above 20%, and 2% come out behind the camera
//         (docs/pose.md). With 5 points it is exact.
//       kRefinedEpnp (default): EPnP followed by Levenberg-Marquardt on all
//         points (RefinePoseLevenbergMarquardt below); with exactly 4 distinct
//         vertices the AP3P solutions (Ke & Roumeliotis, CVPR 2017; one point per
//         vertex, then LM on all points) compete, and the candidate with the
//         lowest RMS reprojection error (all points in front) wins. On the same
//         3000 exact cases: no failure, max relative translation error 2e-15;
//         with 1 px noise max 3.2%. method says which candidate won (kEpnp or kAp3p).
//   - a solution with t_z <= 0 is rejected (kBehindCamera; docs/reference.md, Defects item 6: NVIDIA's port
//     never checks); so is one with a corner at z <= 0 (PnpOptions);
//   - any cv::Exception or non-finite value is kSolverFailed (never NaN, never a
//     throw). The rotation vector is converted with a series expansion near zero
//     (docs/reference.md, Defects item 6: NVIDIA's port divides by its zero norm).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/types.h"
#include "pipeline/pose/pose_result.h"

namespace cpsim {

// Solver for fewer than 6 distinct, non-coplanar vertices (see above).
enum class FewPointsSolver {
  kReferenceEpnp,  // plain EPnP (CenterPose's reference)
  kRefinedEpnp,    // EPnP + LM, and AP3P + LM candidates for 4 vertices; lowest RMS wins
};

struct PnpOptions {
  // Point sets with fewer than 6 distinct vertices that are coplanar go to
  // ITERATIVE's homography initialisation instead of EPnP (which fails on them).
  // false = the reference's literal rule (EPnP whenever fewer than 6 points).
  bool planar_uses_iterative = true;
  // Solver of the few-points branch (kReferenceEpnp = the reference's literal rule).
  FewPointsSolver few_points = FewPointsSolver::kRefinedEpnp;
  // Reject solutions with any corner at z <= 0 (not only the centre, t_z <= 0).
  bool require_corners_in_front = true;
  // Apply CenterPose's post-checks (ReferencePostCheck below); needs the category.
  bool reference_post_checks = false;
  // Limits on the input points (degenerate input is a failure status).
  PointSanityOptions points;

  // Throws InputError("PnpOptions", "<field>", ...) naming the violated field.
  void Check() const;
};

// Solves for cam_from_object of the unit-height cuboid with the given relative
// dims (x/y, 1, z/y; divided by its y so any positive scaling works) from pixel
// points observing its corners. `category` is required (an Objectron category
// name) when options.reference_post_checks is set, else ignored.
//
// Returns status kOk with the pose, dims = relative_dims / relative_dims.y(), the
// 9 keypoints in the camera frame and reprojected, the reference 2D centre and the
// RMS reprojection error; or a failure status with a message: kTooFewPoints,
// kSolverFailed (also for non-positive or non-finite relative dims and degenerate
// points), kBehindCamera, kPostCheck.
// Throws InputError only for caller errors: mismatched sizes, a vertex index
// outside 0..7, invalid intrinsics or options, or post-checks without a category.
PoseResult SolvePnp(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                    const Vec3& relative_dims, const Intrinsics& intrinsics, const PnpOptions& options = {},
                    const std::string& category = "");

// Vertex indices of the reference's list rule (docs/reference.md, PnP item 3):
// point i of an N-point list (N a multiple of 8) observes vertex floor(i / (N/8)). Throws InputError if N is
// not 8k, k >= 1.
std::vector<int> ListVertexIndices(int num_points);
// Vertex indices of the interleaved 16-point list [d0, h0, d1, h1, ...] after
// dropping the invalid heatmap points (heatmap_valid[j] false): the decoder's
// Disp.+Heatmap output (docs/reference.md#decoding). Equals ListVertexIndices(16) when all are valid.
std::vector<int> InterleavedVertexIndices(const std::array<bool, kNumVertices>& heatmap_valid);

// ---- CenterPose's reference post-checks (docs/reference.md#post-checks) ----

enum class PostCheckStatus {
  kOk,              // passed
  kTooManyOutside,  // num_outside >= outside_threshold (the category's count check)
  kCentreOutside,   // the reference centre is not strictly inside (0, 1)^2
};
// "ok", "too_many_outside", "centre_outside".
std::string PostCheckStatusName(PostCheckStatus s);

// The PoseResult shape: status, message, ok(), ToString(); and the counts.
struct PostCheckResult {
  PostCheckStatus status = PostCheckStatus::kOk;
  // Of the 9 normalised points (reference centre + 8 reprojected corners, (x/W, y/H)),
  // how many lie outside [0, 1]^2 (a point on the border counts as inside).
  int num_outside = 0;
  // Reject when num_outside >= this; 0 = no count check for the category.
  int outside_threshold = 0;
  // The reference centre lies strictly inside (0, 1)^2.
  bool center_inside = true;
  // "ok" or why it was rejected.
  std::string message = "ok";

  bool ok() const { return status == PostCheckStatus::kOk; }
  // "<status>: <message>".
  std::string ToString() const;
};

// The count threshold of a category: 6 for book, chair, cereal_box; 3 for camera,
// bottle, cup; 0 (no count check, only the centre check) for every other name
// (bike, laptop, shoe, ...).
int ReferencePostCheckThreshold(const std::string& category);

// Applies the checks to a reference centre (mean of the 8 reprojected corners) and
// the 8 reprojected corners (vertex order), pixels, in an image of width x height:
// reject if num_outside >= threshold (threshold > 0), or if the centre is not
// strictly inside (0, 1)^2 (every category).
PostCheckResult ReferencePostCheck(const Vec2& reference_center_px,
                                   const std::array<Vec2, kNumVertices>& corners_px, int width, int height,
                                   const std::string& category);
// The same on a pose result's reference_center_px and keypoints_px[1..8].
PostCheckResult ReferencePostCheck(const PoseResult& pose, const Intrinsics& intrinsics,
                                   const std::string& category);

// Levenberg-Marquardt refinement of cam_from_object minimising the sum of squared
// pixel reprojection errors of model points X_i (object frame) observed at
// points_px[i] through a pinhole camera without distortion. Parametrisation:
// R <- exp([dw]x) R, t <- t + dt (6 parameters, analytic Jacobian); a step is
// accepted only if it lowers the cost (so the cost never increases); stops after
// max_iterations, or when the step or the relative cost decrease falls below 1e-12.
// Deterministic. Used after EPnP/AP3P in the few-points branch (cv::solvePnPRefineLM
// costs ~120 us for 4 points on the reference machine, this ~2 us).
struct PoseRefinement {
  Rigid3 cam_from_object;  // refined (the input if no step was accepted)
  double initial_rms_px = 0.0;
  double final_rms_px = 0.0;
  int iterations = 0;
  bool improved = false;  // at least one step was accepted
  bool valid = false;     // false if the initial pose puts a point at z <= 0 or is non-finite
};
PoseRefinement RefinePoseLevenbergMarquardt(const std::vector<Vec3>& model_points,
                                            const std::vector<Vec2>& points_px, const Intrinsics& intrinsics,
                                            const Rigid3& initial, int max_iterations = 50);

// Rotation of an OpenCV rotation vector (axis * angle, radians), finite for every
// finite input including the zero vector (series expansion below 1e-8 rad).
Mat3 RotationFromRotationVector(const Vec3& rvec);

}  // namespace cpsim
