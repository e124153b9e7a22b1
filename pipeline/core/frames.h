// Conversions between cpsim's internal OpenCV camera frame (x right, y down,
// z forward) and the OpenGL/ARKit frame of the landscape sensor that Objectron
// and CenterPose's JSON use (docs/reference.md#camera-frames). This is the only place they happen.
//
// CenterPose maps an OpenCV pose to its JSON frame with
//   M = [[0,1,0],[1,0,0],[0,0,-1]],  t_gl = M t_cv = (t_y, t_x, -t_z),  R_gl = M R_cv,
// M is a proper rotation (det +1) and its own inverse. Its projection rule for
// such data, with W x H the (portrait) image size:
//   p = P [X; 1], ndc = p.xyz / p.w, u = (ndc_y + 1)/2 * W, v = (ndc_x + 1)/2 * H.
#pragma once

#include "pipeline/core/camera.h"
#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

// The axis swap M above.
Mat3 CenterPoseAxisSwap();

// A camera-frame point in the other convention (M is an involution: one function
// each way for readability).
Vec3 GlFromCvPoint(const Vec3& p_cv);
Vec3 CvFromGlPoint(const Vec3& p_gl);

// cam_from_object in the other convention (the object frame is unchanged).
Rigid3 GlFromCvPose(const Rigid3& cam_from_object_cv);
Rigid3 CvFromGlPose(const Rigid3& cam_from_object_gl);

// The OpenGL projection matrix P of the landscape sensor such that CenterPose's
// rule above, applied to GlFromCvPoint(X), gives exactly intrinsics.Project(X)
// for every X in front of the camera. near/far in metres set the depth rows.
Mat4 CenterPoseProjectionMatrix(const Intrinsics& intrinsics, double near_m = 0.01, double far_m = 100.0);

// CenterPose's projection rule (docs/reference.md#camera-frames) of an OpenGL-frame point.
Vec2 CenterPoseProject(const Mat4& projection, const Vec3& p_gl, int width, int height);

// Intrinsics recovered from a projection matrix made by CenterPoseProjectionMatrix
// (inverse of that map; exact up to rounding).
Intrinsics IntrinsicsFromCenterPoseProjection(const Mat4& projection, int width, int height);

}  // namespace cpsim
