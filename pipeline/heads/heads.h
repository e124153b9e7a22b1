// Heads: the seven output maps of a CenterPose network for one image (docs/reference.md#heads),
// together with the LetterboxTransform that produced them (docs/reference.md#letterbox).
//
// | head      | channels          | content (grid units)                                   |
// |-----------|-------------------|--------------------------------------------------------|
// | hm        | 1 per class       | object-centre heatmap, AFTER the sigmoid, in [0, 1]    |
// | wh        | 2                 | 2D box width, height                                   |
// | hps       | 16                | (dx, dy) of vertex j at channels 2j, 2j+1, relative to |
// |           |                   | the INTEGER centre cell                                |
// | reg       | 2                 | sub-cell offset of the centre (x, y)                   |
// | hm_hp     | 8                 | one heatmap per vertex, AFTER the sigmoid, in [0, 1]   |
// | hp_offset | 2                 | sub-cell offset (x, y) of vertex peaks, shared by all 8|
// | scale     | 3                 | relative dims (x/y, 1, z/y)                            |
//
// All maps share the grid size (transform.grid_width() x grid_height()).
// Vertex j = Objectron keypoint j + 1 (pipeline/core/cuboid.h).
#pragma once

#include <array>
#include <memory>
#include <string>

#include "pipeline/heads/letterbox.h"
#include "pipeline/heads/tao_decoded.h"
#include "pipeline/heads/tensor.h"

namespace cpsim {

inline constexpr int kNumHeads = 7;
// Head order used everywhere a position matters (ONNX outputs by position,
// iteration): CenterPose's heads dict order.
inline constexpr std::array<const char*, kNumHeads> kHeadNames = {"hm",    "wh",        "hps",  "reg",
                                                                  "hm_hp", "hp_offset", "scale"};
// Channel count per head; 0 for hm (= number of classes, any >= 1).
inline constexpr std::array<int, kNumHeads> kHeadChannels = {0, 2, 16, 2, 8, 2, 3};
// Heads whose values are probabilities (sigmoid applied): hm and hm_hp.
inline constexpr bool IsHeatmapHead(int head_index) { return head_index == 0 || head_index == 4; }

struct Heads {
  Tensor3f hm;                   // (num_classes, H, W)
  Tensor3f wh;                   // (2, H, W)
  Tensor3f hps;                  // (16, H, W)
  Tensor3f reg;                  // (2, H, W)
  Tensor3f hm_hp;                // (8, H, W)
  Tensor3f hp_offset;            // (2, H, W)
  Tensor3f scale;                // (3, H, W)
  LetterboxTransform transform;  // how the grid relates to the image
  // Set by a model in TAO's decoded layout (tao_decoded.h): its rows, grid units
  // of `transform`'s grid; the seven maps are then empty and the decoder reads
  // the rows instead (pipeline/decode/tao_rows.h).
  std::shared_ptr<const TaoDecodedRows> decoded;

  // All maps zero, sized for transform's grid.
  static Heads Zeros(const LetterboxTransform& transform, int num_classes = 1);

  // Head by position in kHeadNames.
  Tensor3f& Get(int head_index);
  const Tensor3f& Get(int head_index) const;

  int num_classes() const { return hm.channels(); }
  int grid_width() const { return hm.width(); }
  int grid_height() const { return hm.height(); }

  // Validates shapes (channel counts, every head on the transform's grid),
  // finiteness and ranges (hm, hm_hp in [0, 1]); decoded heads: empty maps. Throws InputError(source,
  // "head '<name>'...", expectation) for the first violation found.
  void Check(const std::string& source = "heads") const;

  // Bitwise-equal maps, equal transforms and equal decoded rows.
  bool operator==(const Heads& o) const;
};

// The largest |value| a regression head (wh, hps, reg, hp_offset, scale) may
// hold: grid cells or relative dims, so anything larger is no network output
// (and its products would not fit the prediction format's bounds).
inline constexpr float kMaxRegressionHeadValue = 1e6f;

// The per-head part of Heads::Check: channel count for head `head_index`,
// finite values, heatmap range [0, 1], regression values within
// +-kMaxRegressionHeadValue. `source` is named in the error (a file, say).
void CheckHeadTensor(const Tensor3f& t, int head_index, const std::string& source);

}  // namespace cpsim
