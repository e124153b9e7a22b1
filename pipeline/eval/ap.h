// Average precision as the Objectron/CenterPose evaluations define it (docs/reference.md#ap;
// formulas in docs/evaluation.md).
//
// Given a sequence of cumulative true/false positive counts (TP_k, FP_k), k = 1..n,
// and G ground-truth objects:
//   recall_k = TP_k / G,  precision_k = TP_k / (TP_k + FP_k)  (0 when TP_k + FP_k = 0),
//   r = [0, recall_1..n, 1],  p = [0, precision_1..n, 0],
//   p'_i = max_{j >= i} p_j  (non-increasing from the right),
//   AP = sum over i >= 1 with r_i != r_{i-1} of (r_i - r_{i-1}) p'_i.
// (Pascal VOC 2012 as in Objectron's metrics.py compute_ap.) When duplicates all
// count as true positives (centerpose, objectron) recall can exceed 1 and the
// padding step back to 1 is then negative: reproduced as is.
#pragma once

#include <utility>
#include <vector>

namespace cpsim {

// The integration above on given recall/precision sequences (same length).
double VocAveragePrecision(const std::vector<double>& recall, const std::vector<double>& precision);

// Ranked AP (CenterPose): hits[k] is whether the k-th prediction in rank order
// (confidence descending) is a true positive. num_gt > 0.
double RankedAveragePrecision(const std::vector<char>& hits_in_rank_order, double num_gt);

// Frame-order AP (Objectron): per frame, in frame order, the number of hits and
// misses among its predictions; cumulative sums run over frames, one entry per
// frame. num_gt > 0.
double FrameOrderAveragePrecision(const std::vector<std::pair<long long, long long>>& hits_misses_per_frame,
                                  double num_gt);

}  // namespace cpsim
