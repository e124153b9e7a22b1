// 3D intersection over union of oriented boxes (docs/reference.md#iou3d; Objectron's iou.py,
// which CenterPose's evaluation calls).
//
// Algorithm (docs/reference.md#iou3d). For each box in turn as the "source": express the other
// box in the source's axis-aligned frame and clip each of its 6 faces against the
// source's 6 slab planes with Sutherland-Hodgman; the clipped pieces of both
// boxes' faces are exactly the boundary of the intersection polytope A n B.
//
// Volume. Two interchangeable ways, chosen by Iou3dOptions::method:
//  - kClosedForm (default): the divergence theorem over those clipped faces,
//      V = -1/6 sum_faces sum_fan (v0 - o) . ((vi - o) x (vi+1 - o)),
//    (faces are stored inward-oriented, hence the sign) with one common origin o
//    (the first box's centre). This is the volume of the convex hull of the kept
//    points without building the hull; it is exact up to rounding. Clipping is
//    exact (sign tests, intersection placed on the plane). Objectron's plane
//    thickness (1e-6, box units) is used where exact signs are unreliable: a face
//    of one box whose 4 corners all lie within the thickness of a slab plane of the
//    other is "coplanar" with it. Same outward direction: the shared region is
//    counted once (the second box's face is kept, not clipped by that plane; the
//    first box's face on it is skipped); opposite direction: the boxes only touch
//    there, and the intersection volume is 0. Exact shortcuts: boxes separated by
//    a slab plane (within the thickness) give 0, a box with all corners inside
//    the other gives its own volume.
//  - kQhull: Objectron's algorithm literally: its robust Sutherland-Hodgman
//    variant (points within the thickness count as on the plane), the other box's
//    9 keypoints inside the source, and Qhull's convex hull volume of all kept
//    points (the same Qhull that SciPy's ConvexHull wraps). A hull failure (fewer
//    than 4 points, all coplanar) counts as intersection 0, as CenterPose catches
//    the exception and returns 0. Slower; used to cross-check and to reproduce
//    Objectron's numeric output.
//
// IoU = I / (V_A + V_B - I), V = product of the box dims, I clamped to
// [0, min(V_A, V_B)]; I below 1e-12 min(V_A, V_B) (rounding noise of touching
// faces) counts as 0. Defined for every input: non-finite input or a flat box
// (a dimension <= 2 x thickness, or zero volume) gives IoU 0 with a status that
// says why. Never NaN.
//
// Units: any, the same for both boxes; the thickness is in those units (metres
// for cpsim's camera-frame boxes, as in Objectron).
#pragma once

#include <string>
#include <vector>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/types.h"

namespace cpsim {

enum class IouVolumeMethod {
  kClosedForm,  // divergence theorem over the clipped faces (fast, exact)
  kQhull,       // Objectron's kept points + Qhull hull volume (reference behaviour)
};
std::string IouVolumeMethodName(IouVolumeMethod m);  // "closed_form", "qhull"

struct Iou3dOptions {
  // Plane thickness of the Sutherland-Hodgman classification (docs/reference.md#iou3d, Objectron
  // _PLANE_THICKNESS_EPSILON), in box units. Must be in [0, 1e-2].
  double plane_thickness = 1e-6;
  // How the intersection volume is computed (see the file comment).
  IouVolumeMethod method = IouVolumeMethod::kClosedForm;

  // Throws InputError("eval options", "iou.<field>", ...) naming the violated option.
  void Check() const;
};

enum class Iou3dStatus {
  kOk,
  kNonFinite,      // a box has a NaN/Inf coordinate, dim or rotation
  kDegenerateBox,  // a box is flat (a dim <= 2 x plane thickness) or has zero volume
  kHullFailed,     // kQhull only: Qhull rejected the kept points (counted as I = 0)
};
std::string Iou3dStatusName(Iou3dStatus s);  // "ok", "non_finite", "degenerate_box", "hull_failed"
// "ok", or one line saying why a result of that status has IoU 0.
std::string Iou3dStatusMessage(Iou3dStatus s);

struct Iou3dResult {
  Iou3dStatus status = Iou3dStatus::kOk;
  // "ok", or one line saying why the IoU was set to 0 (Iou3dStatusMessage).
  std::string message = "ok";
  double iou = 0.0;           // in [0, 1]
  double intersection = 0.0;  // intersection volume, box units cubed
  double volume_a = 0.0;      // product of the dims (0 when non-finite)
  double volume_b = 0.0;

  // True iff both boxes were valid (a touching or disjoint pair is ok with IoU 0).
  bool ok() const { return status == Iou3dStatus::kOk; }
  // One line: status, IoU, intersection, volumes, message.
  std::string ToString() const;
};

// IoU of two oriented boxes (each: target_from_box pose and dims, same target frame).
Iou3dResult Iou3d(const Box3& a, const Box3& b, const Iou3dOptions& options = {});

// IoU of two boxes given as 9 keypoints each (Objectron order, centre first),
// fitted with FitBox (per-axis size = mean of the 4 edges, pose by least squares).
// Non-finite keypoints give status kNonFinite (FitBox is not run on them).
Iou3dResult Iou3dKeypoints(const Keypoints3& a, const Keypoints3& b, const Iou3dOptions& options = {});

// The points Objectron's algorithm keeps (clipped face vertices of each box
// against the other with the robust thickness rule, plus keypoints inside), in
// the boxes' common frame. Their convex hull is A n B (up to the thickness).
// Used by kQhull and for inspection. Empty for invalid boxes.
std::vector<Vec3> ObjectronIntersectionPoints(const Box3& a, const Box3& b, double plane_thickness = 1e-6);

// Volume of the convex hull of `points` with Qhull; returns false (and leaves
// `volume` 0) if Qhull rejects them (fewer than 4 points, coplanar, non-finite).
bool QhullVolume(const std::vector<Vec3>& points, double* volume);

// The box rotated by `angle_rad` (right-handed) about its own up axis (the box y
// axis, direction keypoint 3 - keypoint 1) through its centre. Dims unchanged.
Box3 RotateBoxAboutUp(const Box3& box, double angle_rad);

// Symmetric IoU (docs/reference.md#symmetric, Defects item 8): the predicted box is rotated about its own up
// axis by 2 pi i / rotations, i = 0 .. rotations-1 (not linspace(0, 2 pi, N),
// whose endpoint repeats angle 0), and the best IoU is kept. Ties: a box with a
// square cross-section reaches the same IoU at four rotations (equal up to
// rounding); among the rotations within kSymmetricIouTieTolerance of the best IoU
// the one whose orientation is nearest the GT's is taken (then the lowest i), so
// the viewpoint errors taken from it do not depend on rounding noise.
inline constexpr double kSymmetricIouTieTolerance = 1e-9;
struct SymmetricIouResult {
  Iou3dResult best;             // IoU of the best rotation
  int best_index = 0;           // i of the best rotation
  double best_angle_rad = 0.0;  // 2 pi best_index / rotations
  Box3 best_box;                // the predicted box rotated by best_angle_rad
};
// rotations >= 1 (1 = no rotation). gt is not rotated.
SymmetricIouResult SymmetricIou3d(const Box3& pred, const Box3& gt, int rotations,
                                  const Iou3dOptions& options = {});

}  // namespace cpsim
