#include "pipeline/eval/matching.h"

#include <algorithm>
#include <numeric>

#include "pipeline/core/error.h"
#include "pipeline/eval/metrics.h"

namespace cpsim {

std::vector<MatchResult> MatchPredictions(const std::vector<MatchInput>& preds,
                                          const std::vector<Keypoints2>& gt, const std::vector<bool>& gt_kept,
                                          bool one_to_one) {
  CPSIM_CHECK(gt.size() == gt_kept.size(), "MatchPredictions: GT size mismatch");
  std::vector<MatchResult> out(preds.size());
  for (size_t p = 0; p < preds.size(); ++p) {
    if (!preds[p].can_match) continue;
    MatchResult& m = out[p];
    for (size_t g = 0; g < gt.size(); ++g) {
      const double d = CornerDistance(preds[p].corners_norm, gt[g]);
      if (m.gt_index < 0 || d < m.distance) {
        m.gt_index = static_cast<int>(g);
        m.distance = d;
      }
    }
    m.outcome = (m.gt_index >= 0 && gt_kept[m.gt_index]) ? MatchOutcome::kMatched : MatchOutcome::kUnmatched;
  }
  if (!one_to_one) return out;
  std::vector<size_t> order(preds.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return preds[a].confidence > preds[b].confidence; });
  std::vector<bool> taken(gt.size(), false);
  for (size_t p : order) {
    MatchResult& m = out[p];
    if (m.outcome != MatchOutcome::kMatched) continue;
    if (taken[m.gt_index]) {
      m.outcome = MatchOutcome::kDuplicate;
    } else {
      taken[m.gt_index] = true;
    }
  }
  return out;
}

}  // namespace cpsim
