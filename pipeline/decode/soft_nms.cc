#include "pipeline/decode/soft_nms.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pipeline/core/error.h"

namespace cpsim {

double IouPlusOne(const Box2& a, const Box2& b) {
  const double iw = std::min(a.x_max, b.x_max) - std::max(a.x_min, b.x_min) + 1.0;
  if (!(iw > 0.0)) return 0.0;
  const double ih = std::min(a.y_max, b.y_max) - std::max(a.y_min, b.y_min) + 1.0;
  if (!(ih > 0.0)) return 0.0;
  const double area_a = (a.x_max - a.x_min + 1.0) * (a.y_max - a.y_min + 1.0);
  const double area_b = (b.x_max - b.x_min + 1.0) * (b.y_max - b.y_min + 1.0);
  const double ua = area_a + area_b - iw * ih;
  return ua > 0.0 ? iw * ih / ua : 0.0;
}

void SoftNmsGaussian(const std::vector<Box2>& boxes, const std::vector<double>& scores, double sigma,
                     double threshold, SoftNmsResult* out) {
  CPSIM_CHECK(out != nullptr && boxes.size() == scores.size() && sigma > 0.0, "SoftNmsGaussian arguments");
  out->kept.clear();
  out->scores.clear();
  out->removed = 0;
  out->overlap_tests = 0;
  size_t n = boxes.size();
  // Working arrays: index into the input and current score.
  std::vector<int>& idx = out->kept;
  std::vector<double>& sc = out->scores;
  idx.resize(n);
  sc.resize(n);
  for (size_t k = 0; k < n; ++k) {
    idx[k] = static_cast<int>(k);
    sc[k] = scores[k];
  }
  for (size_t i = 0; i < n; ++i) {
    size_t maxpos = i;
    for (size_t pos = i + 1; pos < n; ++pos) {
      if (sc[maxpos] < sc[pos]) maxpos = pos;
    }
    std::swap(idx[i], idx[maxpos]);
    std::swap(sc[i], sc[maxpos]);
    const Box2& top = boxes[static_cast<size_t>(idx[i])];
    size_t pos = i + 1;
    while (pos < n) {
      ++out->overlap_tests;
      const double ov = IouPlusOne(top, boxes[static_cast<size_t>(idx[pos])]);
      if (ov > 0.0) {
        sc[pos] *= std::exp(-(ov * ov) / sigma);
        if (sc[pos] < threshold) {
          idx[pos] = idx[n - 1];
          sc[pos] = sc[n - 1];
          --n;
          ++out->removed;
          continue;  // re-examine the box swapped into `pos`
        }
      }
      ++pos;
    }
  }
  idx.resize(n);
  sc.resize(n);
}

}  // namespace cpsim
