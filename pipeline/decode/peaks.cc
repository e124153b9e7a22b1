#include "pipeline/decode/peaks.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pipeline/core/error.h"

namespace cpsim {
namespace {

bool Before(const Peak& a, const Peak& b, int width) {
  if (a.score != b.score) return a.score > b.score;
  if (a.channel != b.channel) return a.channel < b.channel;
  return a.y * width + a.x < b.y * width + b.x;
}

}  // namespace

bool IsPeak(const Tensor3f& map, int c, int x, int y) {
  const int w = map.width(), h = map.height();
  const float* p = map.channel(c);
  const float v = p[y * w + x];
  for (int yy = std::max(0, y - 1); yy <= std::min(h - 1, y + 1); ++yy) {
    for (int xx = std::max(0, x - 1); xx <= std::min(w - 1, x + 1); ++xx) {
      if (p[yy * w + xx] > v) return false;
    }
  }
  return true;
}

void FindPeaks(const Tensor3f& map, int first_channel, int last_channel, float threshold, int k,
               std::vector<Peak>* out, std::vector<float>* scratch) {
  CPSIM_CHECK(out != nullptr && scratch != nullptr && k >= 1, "FindPeaks arguments");
  CPSIM_CHECK(first_channel >= 0 && last_channel < map.channels() && first_channel <= last_channel,
              "FindPeaks channel range");
  out->clear();
  const int w = map.width(), h = map.height();
  scratch->resize(map.plane_size() + static_cast<size_t>(w));
  float* rm = scratch->data();
  float* colmax = rm + map.plane_size();
  for (int c = first_channel; c <= last_channel; ++c) {
    const float* p = map.channel(c);
    // Row maxima over x-1..x+1 (clipped at the ends).
    for (int y = 0; y < h; ++y) {
      const float* row = p + static_cast<ptrdiff_t>(y) * w;
      float* out_row = rm + static_cast<ptrdiff_t>(y) * w;
      if (w == 1) {
        out_row[0] = row[0];
        continue;
      }
      out_row[0] = std::max(row[0], row[1]);
      for (int x = 1; x < w - 1; ++x) out_row[x] = std::max(std::max(row[x - 1], row[x]), row[x + 1]);
      out_row[w - 1] = std::max(row[w - 2], row[w - 1]);
    }
    // Column maxima of the row maxima = the 3x3 maximum; a peak equals it.
    for (int y = 0; y < h; ++y) {
      const float* a = rm + static_cast<ptrdiff_t>(std::max(0, y - 1)) * w;
      const float* b = rm + static_cast<ptrdiff_t>(y) * w;
      const float* d = rm + static_cast<ptrdiff_t>(std::min(h - 1, y + 1)) * w;
      float* m = colmax;
      for (int x = 0; x < w; ++x) m[x] = std::max(std::max(a[x], b[x]), d[x]);
      const float* row = p + static_cast<ptrdiff_t>(y) * w;
      // Blocks of 8 cells without a peak are skipped with one branch.
      int x0 = 0;
      for (; x0 + 8 <= w; x0 += 8) {
        int hits = 0;
        for (int i = 0; i < 8; ++i) hits += (row[x0 + i] > threshold) & (row[x0 + i] >= m[x0 + i]);
        if (hits == 0) continue;
        for (int x = x0; x < x0 + 8; ++x) {
          if (row[x] > threshold && row[x] >= m[x]) out->push_back(Peak{row[x], c, x, y});
        }
      }
      for (int x = x0; x < w; ++x) {
        if (row[x] > threshold && row[x] >= m[x]) out->push_back(Peak{row[x], c, x, y});
      }
    }
  }
  auto before = [w](const Peak& a, const Peak& b) { return Before(a, b, w); };
  if (static_cast<int>(out->size()) > k) {
    std::partial_sort(out->begin(), out->begin() + k, out->end(), before);
    out->resize(static_cast<size_t>(k));
  } else {
    std::sort(out->begin(), out->end(), before);
  }
}

void FindPeaks(const Tensor3f& map, int first_channel, int last_channel, float threshold, int k,
               std::vector<Peak>* out) {
  std::vector<float> scratch;
  FindPeaks(map, first_channel, last_channel, threshold, k, out, &scratch);
}

double PeakSpread(const Tensor3f& map, int c, int x, int y) {
  const int w = map.width(), h = map.height();
  const double v0 = map.at(c, y, x);
  if (!(v0 > 0.0)) return 0.0;
  auto axis_var = [&](double vm, double vp) {
    if (!(vm > 0.0) || !(vp > 0.0)) return 0.0;
    const double d2 = std::log(vm) + std::log(vp) - 2.0 * std::log(v0);
    if (!(d2 < 0.0)) return std::numeric_limits<double>::infinity();
    return -1.0 / d2;
  };
  auto value = [&](int xx, int yy, int mx, int my) {
    // Mirror at the border.
    if (xx < 0 || xx >= w) xx = mx;
    if (yy < 0 || yy >= h) yy = my;
    if (xx < 0 || xx >= w || yy < 0 || yy >= h) return v0;  // a map one cell wide: flat
    return static_cast<double>(map.at(c, yy, xx));
  };
  const double vx = axis_var(value(x - 1, y, x + 1, y), value(x + 1, y, x - 1, y));
  const double vy = axis_var(value(x, y - 1, x, y + 1), value(x, y + 1, x, y - 1));
  return std::sqrt(0.5 * (vx + vy));
}

}  // namespace cpsim
