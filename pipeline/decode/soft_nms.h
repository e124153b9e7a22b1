// Gaussian soft-NMS (Bodla et al., ICCV 2017) exactly as CenterNet's Cython
// soft_nms(boxes, sigma, Nt, threshold, method=2) that CenterPose calls (docs/reference.md#decoding
// step 9):
//   for i in 0..N-1: move the highest-scoring remaining box to position i;
//     for every later box: if it overlaps box i (intersection width and height,
//     "+1" pixel convention, both > 0), score *= exp(-IoU^2 / sigma), with
//     IoU = I / (A_i + A - I), areas (x2 - x1 + 1)(y2 - y1 + 1); a box whose
//     score falls below `threshold` is removed (swapped with the last box, N--).
// The outer index advances on every iteration and N only shrinks, so it
// terminates for any input (NVIDIA's C++ port does not advance when two boxes
// do not overlap and hangs, docs/reference.md, Defects item 6). Boxes are in pixels.
#pragma once

#include <vector>

#include "pipeline/core/types.h"

namespace cpsim {

struct SoftNmsResult {
  std::vector<int> kept;        // input indices of the kept boxes, in output order
  std::vector<double> scores;   // their decayed scores (same order)
  int removed = 0;              // boxes dropped below the threshold
  long long overlap_tests = 0;  // pairs examined (termination diagnostics)
};

// "+1"-convention IoU of two pixel boxes (0 when they do not overlap).
double IouPlusOne(const Box2& a, const Box2& b);

// Requires sigma > 0. `out` keeps its capacity between calls.
void SoftNmsGaussian(const std::vector<Box2>& boxes, const std::vector<double>& scores, double sigma,
                     double threshold, SoftNmsResult* out);

}  // namespace cpsim
