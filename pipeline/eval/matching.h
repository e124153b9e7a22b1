// Matching predictions to ground truth within one frame and category (docs/reference.md#matching).
//
// Distance: Frobenius norm of the 8x2 difference of normalised projected corners
// (CornerDistance). Each prediction looks at every GT target of its category; if
// the nearest one is not kept (visible_fraction <= threshold) the prediction is
// unmatched, as Objectron's match_box does.
//  - nearest (centerpose, objectron): not one-to-one, several predictions may
//    match the same GT and all count.
//  - one-to-one (strict): predictions in confidence order (descending; ties by
//    index), each takes its nearest GT; if that GT was already taken the
//    prediction is a duplicate.
#pragma once

#include <vector>

#include "pipeline/core/types.h"

namespace cpsim {

enum class MatchOutcome {
  kMatched,
  kUnmatched,   // no GT, or the nearest GT is not kept
  kDuplicate,   // one-to-one only: the nearest GT was taken by a higher-confidence prediction
  kNotMatched,  // the prediction did not take part (no usable 2D points)
};

struct MatchInput {
  Keypoints2 corners_norm = ZeroKeypoints2();  // normalised 2D keypoints (1..8 used)
  double confidence = 0.0;
  bool can_match = true;  // false: skipped (kNotMatched), takes no GT
};

struct MatchResult {
  MatchOutcome outcome = MatchOutcome::kNotMatched;
  int gt_index = -1;      // nearest GT (also reported for unmatched/duplicates), -1 if none
  double distance = 0.0;  // its CornerDistance
};

// gt_corners_norm[i] and gt_kept[i] describe GT i. Ties in distance go to the lower index.
std::vector<MatchResult> MatchPredictions(const std::vector<MatchInput>& predictions,
                                          const std::vector<Keypoints2>& gt_corners_norm,
                                          const std::vector<bool>& gt_kept, bool one_to_one);

}  // namespace cpsim
