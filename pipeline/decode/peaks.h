// Heatmap peak extraction (docs/reference.md, Decoding rules 1 and 4): CenterNet's 3x3 max-pool
// NMS followed by top-K.
//
// A cell is a peak iff its value equals the maximum of its 3x3 neighbourhood
// (cells outside the map are ignored, as max-pool padding is), compared
// exactly: plateaus keep every cell. FindPeaks returns the peaks whose value
// exceeds `threshold`, the `k` highest, sorted by value (descending), ties by
// lower channel, then lower flat index y * W + x. This equals "NMS, top-K over
// all cells, then drop values <= threshold" as the reference does it, because
// the threshold commutes with the top-K selection (up to the order of exact
// ties, which the reference leaves to torch.topk).
#pragma once

#include <vector>

#include "pipeline/heads/tensor.h"

namespace cpsim {

struct Peak {
  float score = 0.0f;  // heatmap value at the cell
  int channel = 0;     // class (hm) or vertex (hm_hp)
  int x = 0;           // grid column
  int y = 0;           // grid row
};

// Appends to `out` (cleared first) the top-k peaks with value > threshold over
// the channels [first_channel, last_channel] of `map`. The 3x3 maximum is
// computed separably (row max, then column max) into `scratch`; `out` and
// `scratch` keep their capacity between calls (no allocation once warm).
void FindPeaks(const Tensor3f& map, int first_channel, int last_channel, float threshold, int k,
               std::vector<Peak>* out, std::vector<float>* scratch);
// As above with a temporary scratch buffer.
void FindPeaks(const Tensor3f& map, int first_channel, int last_channel, float threshold, int k,
               std::vector<Peak>* out);

// True iff cell (x, y) of channel c equals its 3x3 maximum.
bool IsPeak(const Tensor3f& map, int c, int x, int y);

// Spread (standard deviation, grid cells) of the heatmap mode at a peak, from
// the curvature of the log-heatmap: per axis, sigma^2 = -1 / (ln v(-1) + ln v(+1)
// - 2 ln v(0)) using the neighbours (one neighbour mirrored at the map border);
// the result is sqrt of the mean of the two axes' variances. Exact for a
// Gaussian exp(-d^2 / (2 sigma^2)) peak. A zero neighbour gives 0 (a sharp
// peak); a flat or non-concave axis gives +infinity. Callers clamp.
double PeakSpread(const Tensor3f& map, int c, int x, int y);

}  // namespace cpsim
