// Oracle encoder: the exact CenterPose training targets of a frame (docs/reference.md#training-targets),
// i.e. what a perfect network outputs. Also the painting stage that the
// synthetic network (synthetic_network.h) reuses: ground truth -> ObjectTarget
// list -> (perturbation) -> PaintTargets -> Heads.
//
// Per target object (FrameAnnotation objects with is_target), in grid units:
//  - skipped if any keypoint is behind the camera (z <= 0; no meaningful
//    projected cuboid), or if its projected centre (keypoint 0) is outside the
//    image and at most 4 of its 8 corners are inside (CenterPose's rule);
//  - box = axis-aligned bounds of the 8 projected corners mapped to the grid,
//    clipped to [0, grid_w - 1] x [0, grid_h - 1]; skipped unless w, h > 0;
//  - centre = centre of the clipped box; ct_int = floor(centre);
//    reg = centre - ct_int; wh = (box width, box height);
//  - radius r = max(0, int(GaussianRadius(ceil h, ceil w, 0.7))); the centre
//    Gaussian exp(-(dx^2+dy^2)/(2 sigma^2)), sigma = (2r+1)/6, on a
//    (2r+1)^2 window, peak 1, pasted into hm[class] at ct_int by element-wise max;
//  - vertex j counts iff its projection is inside the image (camera.h
//    convention, Intrinsics::Contains) and inside the grid (0 <= x < grid_w);
//    then hps[2j..2j+1] = pt - ct_int, a Gaussian of the same radius on
//    hm_hp[j] at floor(pt), and hp_offset = pt - floor(pt) at floor(pt) (the
//    TRUE fraction; OracleOptions::reference_truncation reproduces CenterPose's
//    integer truncation, which makes hp_offset 0, docs/reference.md, Defects item 2);
//  - scale = RelativeDims(dims) = (x/y, 1, z/y).
//
// What the oracle writes away from those cells (the training targets leave them
// unsupervised; a real network outputs something everywhere, and the decoder
// reads regression maps only at heatmap peaks):
//  - hps is written for ALL 8 vertices, also those outside the image or grid
//    (the training target masks them; the oracle writes the exact
//    extrapolation, as a trained network approximates it);
//  - wh, reg, hps and scale are copied unchanged from the centre cell to the
//    cells of the object's footprint, the (2R+1)^2 window around ct_int with
//    R = max(r, fill_radius); where footprints overlap, a cell takes the values
//    of the object whose Gaussian (times its peak height) is largest there, and
//    every exact centre cell is written last, so it always holds its own
//    object's targets. hp_offset is filled the same way around each vertex
//    cell (shared by the 8 channels). This is the "smooth network" behaviour:
//    a peak one cell off reads the centre cell's values;
//  - everything else is 0 (hm, hm_hp: no peak; regressions: 0).
// fill_radius = -1 writes the training targets only (centre and vertex cells).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/heads/heads.h"

namespace cpsim {

struct OracleOptions {
  // Reproduce CenterPose's targets: keypoints truncated to integers before
  // encoding, so hp_offset = 0 and hps = int(pt) - ct_int (docs/reference.md, Defects item 2).
  bool reference_truncation = false;
  // CenterNet's gaussian_radius min_overlap, in (0, 1).
  double min_overlap = 0.7;
  // Footprint half-size R = max(r, fill_radius) of the regression fill (cells);
  // -1 = training targets only (no fill). In [-1, 64].
  int fill_radius = 2;
  // Number of hm channels; every target object has class 0. In [1, 1000].
  int num_classes = 1;

  // Throws InputError("oracle options", "key '<field>'", ...).
  void Check() const;
};

// One vertex of an ObjectTarget.
struct VertexTarget {
  bool has_peak = false;         // paint a peak on hm_hp[j]
  Vec2 position = Vec2::Zero();  // grid; peak at floor(position), hp_offset = fraction
  double peak = 1.0;             // peak height in (0, 1]
};

// What PaintTargets paints for one object (grid units).
struct ObjectTarget {
  int object_index = -1;  // into FrameAnnotation::objects (-1: not from the annotation)
  int instance_id = 0;
  int class_id = 0;
  Box2 box;                    // clipped 2D box (grid), the oracle's wh source
  Vec2 center = Vec2::Zero();  // true centre of the clipped box
  int radius = 0;              // Gaussian radius (cells)
  // Heatmap centre: Gaussian at floor(peak_center) with height `peak`;
  // reg = peak_center - floor(peak_center). Oracle: peak_center = center, peak 1.
  Vec2 peak_center = Vec2::Zero();
  double peak = 1.0;
  bool has_peak = true;    // false: the object is missed (no centre peak)
  Vec2 wh = Vec2::Zero();  // written to wh
  // Cell the hps offsets are relative to (hps_j = displacement_j - hps_origin).
  // Oracle: floor(center) = the peak cell.
  Vec2 hps_origin = Vec2::Zero();
  std::array<Vec2, kNumVertices> displacement = ZeroArray<Vec2, kNumVertices>();  // absolute grid points
  std::array<VertexTarget, kNumVertices> vertices{};
  Vec3 scale = Vec3::Ones();
  // Set by the synthetic network: a false-positive peak (no annotation object),
  // and a 180-degree yaw confusion applied to this object.
  bool false_positive = false;
  bool yaw_flipped = false;
  // Per-vertex, from the geometry: projection inside the image, inside the grid.
  std::array<bool, kNumVertices> vertex_in_image{};
  std::array<bool, kNumVertices> vertex_in_grid{};
};

// CenterNet's gaussian_radius(det_size = (height, width), min_overlap) with its
// three candidate radii in the published "/2" form (not /(2a)); returns the
// minimum (not yet truncated). Height and width in cells.
double GaussianRadius(double height, double width, double min_overlap = 0.7);

// CenterNet's draw_umich_gaussian: pastes peak * exp(-(dx^2+dy^2)/(2 sigma^2)),
// sigma = (2 radius + 1) / 6, on the (2 radius + 1)^2 window centred at cell
// (cx, cy) of channel c, clipped to the map, by element-wise max.
void DrawGaussian(Tensor3f& map, int channel, int cx, int cy, int radius, double peak = 1.0);

// The targets of every kept target object, in annotation order.
std::vector<ObjectTarget> OracleTargets(const FrameAnnotation& frame, const LetterboxTransform& transform,
                                        const OracleOptions& options = {});

// Paints targets into zeroed heads (rules above); `targets` may be modified
// copies of OracleTargets or made by hand.
Heads PaintTargets(const std::vector<ObjectTarget>& targets, const LetterboxTransform& transform,
                   const OracleOptions& options = {});

// PaintTargets(OracleTargets(frame, transform, options), transform, options).
Heads EncodeOracle(const FrameAnnotation& frame, const LetterboxTransform& transform,
                   const OracleOptions& options = {});

}  // namespace cpsim
