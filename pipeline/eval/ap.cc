#include "pipeline/eval/ap.h"

#include <algorithm>

#include "pipeline/core/error.h"

namespace cpsim {

double VocAveragePrecision(const std::vector<double>& recall, const std::vector<double>& precision) {
  CPSIM_CHECK(recall.size() == precision.size(), "VocAveragePrecision: size mismatch");
  const size_t n = recall.size() + 2;
  std::vector<double> r(n), p(n);
  r[0] = 0.0;
  p[0] = 0.0;
  for (size_t i = 0; i < recall.size(); ++i) {
    r[i + 1] = recall[i];
    p[i + 1] = precision[i];
  }
  r[n - 1] = 1.0;
  p[n - 1] = 0.0;
  for (size_t i = n - 1; i-- > 0;) p[i] = std::max(p[i], p[i + 1]);
  double ap = 0.0;
  for (size_t i = 1; i < n; ++i) {
    if (r[i] != r[i - 1]) ap += (r[i] - r[i - 1]) * p[i];
  }
  return ap;
}

double RankedAveragePrecision(const std::vector<char>& hits, double num_gt) {
  CPSIM_CHECK(num_gt > 0.0, "RankedAveragePrecision: no ground truth");
  std::vector<double> recall(hits.size()), precision(hits.size());
  double tp = 0.0, fp = 0.0;
  for (size_t k = 0; k < hits.size(); ++k) {
    if (hits[k]) {
      tp += 1.0;
    } else {
      fp += 1.0;
    }
    recall[k] = tp / num_gt;
    precision[k] = tp / (tp + fp);
  }
  return VocAveragePrecision(recall, precision);
}

double FrameOrderAveragePrecision(const std::vector<std::pair<long long, long long>>& per_frame,
                                  double num_gt) {
  CPSIM_CHECK(num_gt > 0.0, "FrameOrderAveragePrecision: no ground truth");
  std::vector<double> recall(per_frame.size()), precision(per_frame.size());
  double tp = 0.0, fp = 0.0;
  for (size_t k = 0; k < per_frame.size(); ++k) {
    tp += static_cast<double>(per_frame[k].first);
    fp += static_cast<double>(per_frame[k].second);
    recall[k] = tp / num_gt;
    precision[k] = (tp + fp) != 0.0 ? tp / (tp + fp) : 0.0;
  }
  return VocAveragePrecision(recall, precision);
}

}  // namespace cpsim
