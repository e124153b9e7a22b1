// The Objectron cuboid (docs/reference.md#keypoint-order).
//
// Object frame: +y up (gravity), +z front, +x completes a right-handed frame; the
// box centre is the origin. Keypoint 0 is the centre; corner keypoint
//   i = 1 + 4*[x>0] + 2*[y>0] + [z>0],
// so a box with dims (w, h, d) has corner i at (+-w/2, +-h/2, +-d/2) with the signs
// of that rule. Vertex j = i - 1 (0..7) indexes corners alone, as the heads do.
#pragma once

#include <array>
#include <string>

#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"

namespace cpsim {

// Keypoint index of the corner with the given signs (true = positive).
constexpr int CornerKeypointIndex(bool x_pos, bool y_pos, bool z_pos) {
  return 1 + 4 * (x_pos ? 1 : 0) + 2 * (y_pos ? 1 : 0) + (z_pos ? 1 : 0);
}

// The 12 edges as keypoint-index pairs: 4 along x, then 4 along y, then 4 along z.
inline constexpr std::array<std::array<int, 2>, 12> kCuboidEdges = {{
    {1, 5},
    {2, 6},
    {3, 7},
    {4, 8},  // along x
    {1, 3},
    {5, 7},
    {2, 4},
    {6, 8},  // along y
    {1, 2},
    {3, 4},
    {5, 6},
    {7, 8},  // along z
}};

// The 6 faces as keypoint-index quads in cyclic order:
// +x, -x, +y (top), -y (bottom), +z (front), -z (back).
inline constexpr std::array<std::array<int, 4>, 6> kCuboidFaces = {{
    {5, 6, 8, 7},
    {1, 3, 4, 2},
    {3, 7, 8, 4},
    {1, 2, 6, 5},
    {2, 4, 8, 6},
    {1, 5, 7, 3},
}};

// Keypoint permutation of a horizontal image flip (swaps the +-x corners).
inline constexpr std::array<int, kNumKeypoints> kFlipPermutation = {0, 5, 6, 7, 8, 1, 2, 3, 4};

// Keypoints of a box with dims (w, h, d) in its own frame (centre first).
Keypoints3 CuboidKeypoints(const Vec3& dims);
// Keypoints of the unit cube (dims 1, 1, 1).
Keypoints3 UnitCuboidKeypoints();

// Relative dims (x/y, 1, z/y) of metric dims (docs/reference.md#relative-dims). Requires dims.y() > 0.
Vec3 RelativeDims(const Vec3& dims);

// An oriented 3D box: pose of its frame in some target frame, and its dims.
struct Box3 {
  Rigid3 target_from_box;
  Vec3 dims = Vec3::Ones();

  // The 9 keypoints in the target frame.
  Keypoints3 Keypoints() const;
  double Volume() const { return dims.x() * dims.y() * dims.z(); }
  std::string ToString() const;
};

// Applies a transform to every keypoint.
Keypoints3 TransformKeypoints(const Rigid3& target_from_source, const Keypoints3& kps);

// Projects every keypoint (pixel coordinates); points behind the camera give
// non-finite or meaningless values, so callers check z first.
struct Intrinsics;
Keypoints2 ProjectKeypoints(const Intrinsics& intrinsics, const Keypoints3& kps_cam);

// Fits a box to 9 keypoints (Objectron's rule, docs/reference.md#iou3d): the size along each axis
// is the mean length of that axis's 4 edges; the pose is the least-squares
// rigid fit (Kabsch) of the sized canonical box to the 9 points. Exact for
// keypoints of a true box.
Box3 FitBox(const Keypoints3& kps);

}  // namespace cpsim
