// The decoded output layout of TAO's CenterPose exports (what Isaac ROS's
// CenterPose node consumes; docs/heads.md, "Decoded layout"): the decoder runs
// inside the graph, which outputs K rows (K = 100) instead of the 7 dense heads:
//
// | output                | shape     | content (grid units of the output field)                          |
// |-----------------------|-----------|-------------------------------------------------------------------|
// | bboxes                | [1, K, 4] | x1, y1, x2, y2                                                    |
// | scores                | [1, K, 1] | centre peak score (after the sigmoid), in [0, 1]                  |
// | kps                   | [1, K, 16]| heatmap keypoint where valid and near the box, else displacement  |
// | clses                 | [1, K, 1] | class index (an integer >= 0)                                     |
// | obj_scale             | [1, K, 3] | relative dims at the peak, about (w/h, 1, d/h)                    |
// | kps_displacement_mean | [1, K, 16]| centre + regressed offsets (8 vertices, x y interleaved)          |
// | kps_heatmap_mean      | [1, K, 16]| the gated nearest vertex-heatmap peak; -10000 where none          |
//
// An ONNX model whose outputs include all seven names is read in this layout
// (onnx_model.h); the rows travel in Heads::decoded and the decoder maps them
// to image pixels (pipeline/decode/tao_rows.h).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/types.h"

namespace cpsim {

inline constexpr int kTaoNumOutputs = 7;
inline constexpr std::array<const char*, kTaoNumOutputs> kTaoOutputNames = {
    "bboxes", "scores", "kps", "clses", "obj_scale", "kps_displacement_mean", "kps_heatmap_mean"};
// The last dimension of each output, in kTaoOutputNames order.
inline constexpr std::array<int, kTaoNumOutputs> kTaoOutputWidths = {4, 1, 16, 1, 3, 16, 16};
// Rows accepted per output (TAO exports K = 100).
inline constexpr int kTaoMaxRows = 10000;
// Class indices accepted.
inline constexpr int kTaoMaxClasses = 1000;

// One row, grid units.
struct TaoDecodedRow {
  double score = 0.0;
  int class_id = 0;
  Box2 bbox;
  std::array<Vec2, 8> kps{};
  std::array<Vec2, 8> kps_displacement_mean{};
  std::array<Vec2, 8> kps_heatmap_mean{};  // (-10000, -10000) where none
  Vec3 obj_scale = Vec3::Ones();

  bool operator==(const TaoDecodedRow& o) const;
};

struct TaoDecodedRows {
  std::vector<TaoDecodedRow> rows;  // in the model's row order
  int num_classes() const;          // 1 + the largest class index (1 when there are no rows)
  bool operator==(const TaoDecodedRows& o) const { return rows == o.rows; }
};

// True iff every name of kTaoOutputNames is among `outputs`.
bool IsTaoDecodedLayout(const std::vector<std::string>& outputs);
// True iff `outputs` holds a name only the decoded layout has (bboxes, obj_scale,
// kps_displacement_mean, kps_heatmap_mean): a model meant in that layout.
bool LooksLikeTaoDecodedLayout(const std::vector<std::string>& outputs);
// The kTaoOutputNames missing from `outputs`, comma-separated ("" if none).
std::string MissingTaoOutputs(const std::vector<std::string>& outputs);

// Reads the forward outputs (in kTaoOutputNames order). Throws
// InputError(file, "output '<name>'", ...) for a shape other than a float32
// [1, K, width] with the same K (1..kTaoMaxRows) for all, a value that is not
// finite or beyond +-1e6, a score outside [0, 1], a class that is not an
// integer in [0, kTaoMaxClasses), or a heatmap keypoint half a sentinel.
TaoDecodedRows ReadTaoDecodedOutputs(const std::vector<cv::Mat>& outputs, const std::string& file);

}  // namespace cpsim
