// Keypoint lifting: the "no dim. pred." ablation of CenterPose's Table III, i.e.
// MobilePose/Objectron's EPnP with 4 FIXED control points (docs/reference.md#lifting). No dims are
// given: the 8 projected corners determine a parallelepiped up to one scale factor.
//
// Algorithm, exactly as docs/reference.md#lifting writes it (docs/pose.md, "Keypoint lifting"):
//   - NDC intrinsics from the OpenGL projection P of the landscape sensor
//     (core CenterPoseProjectionMatrix): fx = P(0,0), fy = P(1,1), cx = P(0,2),
//     cy = P(1,2) (other entries unused, as in the reference);
//   - the NDC (u, v) of a pixel is the inverse of CenterPose's projection rule
//     (docs/reference.md#camera-frames, note the swap): u = ndc_x = 2 row / H - 1, v = ndc_y = 2 col / W - 1
//     (CenterPoseNdcFromPixel);
//   - control points C (4x3, OpenGL camera frame): C_0 = box centre, C_1..C_3 =
//     centre + half the box's x, y, z edge vectors; corner j = sum_k alpha[j][k] C_k
//     with the barycentric rows alpha = [4,-1,-1,-1] [2,-1,-1,1] [2,-1,1,-1]
//     [0,-1,1,1] [2,1,-1,-1] [0,1,-1,1] [0,1,1,-1] [-2,1,1,1] (vertex order);
//   - each observed corner gives two rows of m (2N x 12; 16 x 12 for the 8
//     corners): m[2i,3k] = fx a_k, m[2i,3k+2] = (cx + u) a_k,
//     m[2i+1,3k+1] = fy a_k, m[2i+1,3k+2] = (cy + v) a_k (the projection
//     equations P00 X + (P02 + ndc_x) Z = 0, P11 Y + (P12 + ndc_y) Z = 0);
//   - C = the eigenvector of m^T m with the smallest eigenvalue (unit norm,
//     reshaped row-major to 4x3), negated if the centre has z > 0 (OpenGL:
//     visible points have z < 0); corners = alpha C, keypoint 0 = C_0;
//   - converted to the OpenCV frame (core CvFromGlPoint); core FitBox fits a box
//     (its own, free aspect ratio) to the 9 points; everything is then divided by
//     the fitted height so the result is in unit-height model units like PnP's.
// The reference lifts exactly the 8 corners; cpsim accepts any list with explicit
// vertex indices and at least 6 distinct vertices (12 equations for the 11
// unknowns up to scale); extra points (the 16-point list) add rows.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/types.h"
#include "pipeline/pose/pose_result.h"

namespace cpsim {

struct LiftingOptions {
  // Limits on the input points (degenerate input is a failure status).
  PointSanityOptions points;
  // Reject a lifted box with any corner at z <= 0 (the centre is in front by the sign rule).
  bool require_corners_in_front = true;
  // Fail as ambiguous (kSolverFailed) if the second-smallest eigenvalue of m^T m
  // is below this times the largest: the null space is not one-dimensional.
  double min_relative_eigenvalue_gap = 1e-14;

  // Throws InputError("LiftingOptions", "<field>", ...) naming the violated field.
  void Check() const;
};

struct LiftingResult {
  // The fitted box: status, cam_from_object (OpenCV), dims = fitted relative dims
  // (x/y, 1, z/y), keypoints, reprojections and RMS error against the input points.
  PoseResult pose;
  // The 9 lifted points themselves (centre = C_0, then alpha C), OpenCV camera
  // frame, divided by the fitted box's height (not exactly a box under noise).
  Keypoints3 lifted_cam = ZeroKeypoints3();
  // The raw solution as docs/reference.md#lifting writes it: OpenGL camera frame, the unit-norm
  // eigenvector's scale (zero on early failure).
  Keypoints3 lifted_gl = ZeroKeypoints3();
  // The two smallest eigenvalues of m^T m (ascending); 0 and > 0 for exact input.
  double smallest_eigenvalue = 0.0;
  double second_eigenvalue = 0.0;
};

// The barycentric weights alpha (8 vertices x 4 control points), docs/reference.md#lifting.
const std::array<std::array<double, 4>, kNumVertices>& LiftingAlphas();

// NDC (ndc_x, ndc_y) of a pixel coordinate under CenterPose's projection rule
// (docs/reference.md#camera-frames): the exact inverse of core CenterPoseProject, i.e.
// ndc_x = 2 px.y / height - 1, ndc_y = 2 px.x / width - 1.
Vec2 CenterPoseNdcFromPixel(const Vec2& px, int width, int height);

// Lifts pixel points observing corners vertex_indices[i] (0..7) of an unknown box
// seen through `projection` (OpenGL, landscape, as CenterPose's JSON stores it) in
// a width x height portrait image. Status kTooFewPoints below 6 points or 6
// distinct vertices; kSolverFailed for degenerate points or an ambiguous null
// space; kBehindCamera if the box is not in front. Throws InputError only for
// caller errors (sizes, vertex indices, options, a projection whose intrinsics
// fail Intrinsics::Check).
LiftingResult LiftKeypoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                            const Mat4& projection, int width, int height,
                            const LiftingOptions& options = {});
// The same with P = CenterPoseProjectionMatrix(intrinsics).
LiftingResult LiftKeypoints(const std::vector<Vec2>& points_px, const std::vector<int>& vertex_indices,
                            const Intrinsics& intrinsics, const LiftingOptions& options = {});

}  // namespace cpsim
