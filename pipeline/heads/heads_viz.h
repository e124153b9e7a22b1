// Pictures of head sets, for looking at them (cpsim show, docs, debugging).
#pragma once

#include <opencv2/core.hpp>

#include "pipeline/heads/heads.h"

namespace cpsim {

// An 8-bit BGR picture of the heatmaps on the grid, each cell drawn as a
// `cell_pixels` square: red = max over classes of hm, green = max over the 8
// vertices of hm_hp, blue = 0. If `image_bgr` is given (8-bit BGR, the frame's
// image), it is warped to the grid with the heads' transform and shown dimmed
// underneath (letterbox border black), so misplaced peaks are visible.
cv::Mat RenderHeatmaps(const Heads& heads, int cell_pixels = 4, const cv::Mat* image_bgr = nullptr);

}  // namespace cpsim
