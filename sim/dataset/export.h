// Exporters of cpsim's ground truth to the layouts other training code reads
// (docs/formats.md, "Exports").
//
// CenterPose layout (docs/reference.md#annotation-format): one JSON per image, in the OpenGL/ARKit camera
// frame of the landscape sensor (core/frames.h), with its projection matrix, so
// that CenterPose's own loader reads a cpsim dataset unchanged:
//   camera_data {width, height, camera_view_matrix (cam_gl_from_world, 4x4),
//                camera_projection_matrix (4x4), location_world, quaternion_world_xyzw
//                (world_from_cam_gl), intrinsics {fx, fy, cx, cy}}
//   objects[] {class, name, provenance, location, quaternion_xyzw (object -> camera,
//              OpenGL), projected_cuboid (9x2 px, 0 = centre), scale (3, metres),
//              keypoints_3d (9x3, OpenGL camera frame), [mug], [symmetric]}
//   AR_data {plane_center, plane_normal} (OpenGL camera frame)
// Objectron has no mug category: mugs are exported as class "cup" with "mug": true
// (cups get "mug": false). Chairs get "symmetric" as a JSON boolean.
//
// DOPE/NVISII layout: OpenCV camera frame, metres; cuboid corners in DOPE's order
// (8 corners, then the centroid), see kDopeFromObjectron.
#pragma once

#include <array>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"

namespace cpsim::sim {

// DOPE cuboid index d (0..8) -> Objectron keypoint index. DOPE's order is
// FrontTopRight, FrontTopLeft, FrontBottomLeft, FrontBottomRight, RearTopRight,
// RearTopLeft, RearBottomLeft, RearBottomRight, Centre with right = +x, top = +y,
// front = +z of the Objectron object frame.
inline constexpr std::array<int, 9> kDopeFromObjectron = {8, 4, 2, 6, 7, 3, 1, 5, 0};

// CenterPose pairs NAME.png with NAME.json; its layout has no image key.
OrderedJson ToCenterPoseJson(const FrameAnnotation& frame);
OrderedJson DopeJsonFromAnnotation(const FrameAnnotation& frame, const std::string& image_file);

// The Objectron-order keypoints (camera frame, OpenCV, metres) of every object of a
// DOPE JSON document written by DopeJsonFromAnnotation (for round-trip checks and users' tools).
std::vector<Keypoints3> ReadDopeKeypoints3d(const Json& dope, const JsonPath& at);
std::vector<Keypoints2> ReadDopeProjectedCuboid(const Json& dope, const JsonPath& at);

}  // namespace cpsim::sim
