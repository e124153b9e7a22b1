// Per-prediction error metrics of the Objectron protocol (docs/reference.md#metrics).
//
// Frames and units: 2D quantities in normalised image coordinates (x / W, y / H)
// of pixel coordinates with the convention of pipeline/core/camera.h (the
// normalisation Objectron's labels use); 3D quantities in one common frame (the
// OpenCV camera frame in cpsim), metres. Angles in degrees.
//
// Every function here is defined for finite inputs and returns a finite value;
// callers (the Evaluator) check finiteness first and substitute worst values.
#pragma once

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/types.h"

namespace cpsim {

// (x / width, y / height) of every keypoint.
Keypoints2 NormalizeKeypoints(const Keypoints2& px, int width, int height);

// 2D error: mean over the 8 corners (keypoints 1..8, the centre is not used) of
// the Euclidean distance between predicted and GT normalised points.
double Error2d(const Keypoints2& pred_norm, const Keypoints2& gt_norm);

// Matching distance: Frobenius norm of the 8x2 difference of normalised corners
// (Objectron's match_box).
double CornerDistance(const Keypoints2& a_norm, const Keypoints2& b_norm);

// Keypoints rotated by angle_rad (right-handed) about the box's own up axis: the
// line through keypoint 0 (centre) along keypoint 3 - keypoint 1. A degenerate
// axis (coincident corners) leaves the keypoints unchanged.
Keypoints3 RotateKeypointsAboutUp(const Keypoints3& kps, double angle_rad);

// Symmetric 2D error (docs/reference.md#symmetric): the minimum over i = 0..rotations-1 of Error2d
// against the GT rotated about its up axis by 2 pi i / rotations and projected
// with `intrinsics`; i = 0 uses gt_norm as given. Rotations that put a corner
// behind the camera (z <= 0) are skipped.
struct SymmetricError2d {
  double error = 0.0;
  int best_index = 0;  // i of the minimum
};
SymmetricError2d MinError2dOverGtRotations(const Keypoints2& pred_norm, const Keypoints2& gt_norm,
                                           const Keypoints3& gt_cam, const Intrinsics& intrinsics,
                                           int rotations);

// Viewpoint of a box (docs/reference.md#metrics; Objectron compute_viewpoint): the camera position
// (x, y, z) in the box frame (metric, +y up, +z front), azimuth = atan2(z, x),
// elevation = atan2(y, hypot(x, z)), degrees. `cam_from_box` maps box to camera
// coordinates (camera at the origin). The convention of the camera axes does not
// matter: the camera centre is the same point in OpenCV and OpenGL frames.
struct Viewpoint {
  double azimuth_deg = 0.0;    // (-180, 180]
  double elevation_deg = 0.0;  // [-90, 90]
};
Vec3 CameraPositionInBox(const Rigid3& cam_from_box);
Viewpoint ComputeViewpoint(const Rigid3& cam_from_box);

// |a - b| wrapped to [0, 180]: 360 - |a - b| when that is larger than 180
// (a, b in (-180, 180]).
double AzimuthErrorDeg(double azimuth_a_deg, double azimuth_b_deg);

struct ViewpointError {
  double azimuth_deg = 0.0;    // wrapped, [0, 180]
  double elevation_deg = 0.0;  // |difference|, [0, 180]
};
ViewpointError ComputeViewpointError(const Rigid3& pred_cam_from_box, const Rigid3& gt_cam_from_box);

// Relative dimension error (docs/reference.md#metrics, paper Table III): sum over the three axes of
// |r_pred - r_gt| / r_gt with r = dims / dims_y. Requires positive dims.
double RelativeDimsError(const Vec3& pred_dims, const Vec3& gt_dims);

// Metric-scale error: relative error of the recovered height |h_pred - h_gt| / h_gt
// (the predicted box is relative dims x scale factor, so its height is the
// recovered scale). Requires gt_dims.y() > 0.
double MetricScaleError(const Vec3& pred_dims, const Vec3& gt_dims);

// ADD: mean over the 9 keypoints of |pred_i - gt_i|. ADD-S: mean over the
// predicted keypoints of the distance to the nearest GT keypoint (Objectron
// compute_average_distance; PoseCNN). Same units as the input (metres).
double AddError(const Keypoints3& pred, const Keypoints3& gt);
double AddSError(const Keypoints3& pred, const Keypoints3& gt);

}  // namespace cpsim
