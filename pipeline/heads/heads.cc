#include "pipeline/heads/heads.h"

#include <cmath>
#include <sstream>

#include "pipeline/core/error.h"

namespace cpsim {

Heads Heads::Zeros(const LetterboxTransform& transform, int num_classes) {
  CPSIM_CHECK(num_classes >= 1, "num_classes >= 1");
  Heads h;
  h.transform = transform;
  const int gh = transform.grid_height(), gw = transform.grid_width();
  h.hm = Tensor3f(num_classes, gh, gw);
  h.wh = Tensor3f(2, gh, gw);
  h.hps = Tensor3f(16, gh, gw);
  h.reg = Tensor3f(2, gh, gw);
  h.hm_hp = Tensor3f(8, gh, gw);
  h.hp_offset = Tensor3f(2, gh, gw);
  h.scale = Tensor3f(3, gh, gw);
  return h;
}

Tensor3f& Heads::Get(int i) {
  switch (i) {
    case 0:
      return hm;
    case 1:
      return wh;
    case 2:
      return hps;
    case 3:
      return reg;
    case 4:
      return hm_hp;
    case 5:
      return hp_offset;
    case 6:
      return scale;
  }
  CPSIM_CHECK(false, "head index out of range");
  return hm;
}

const Tensor3f& Heads::Get(int i) const { return const_cast<Heads*>(this)->Get(i); }

void CheckHeadTensor(const Tensor3f& t, int i, const std::string& source) {
  const std::string where = std::string("head '") + kHeadNames[static_cast<size_t>(i)] + "'";
  if (t.empty())
    throw InputError(source, where, "expected a non-empty (C, H, W) tensor, got " + t.ShapeString());
  const int want = kHeadChannels[static_cast<size_t>(i)];
  if (want > 0 && t.channels() != want) {
    throw InputError(source, where,
                     "expected " + std::to_string(want) + " channels, got shape " + t.ShapeString());
  }
  const float* d = t.data();
  const bool heat = IsHeatmapHead(i);
  for (size_t k = 0; k < t.size(); ++k) {
    const float v = d[k];
    // Regression heads are grid cells or relative dims: a value beyond +-1e6 is no
    // network output, and its products would overflow what a prediction can hold.
    const bool bad = !std::isfinite(v) || (heat && !(v >= 0.0f && v <= 1.0f)) ||
                     (!heat && std::abs(v) > kMaxRegressionHeadValue);
    if (bad) {
      const size_t plane = t.plane_size();
      const size_t c = k / plane, y = (k % plane) / static_cast<size_t>(t.width()),
                   x = k % static_cast<size_t>(t.width());
      std::ostringstream s;
      s << where << " at (c=" << c << ", y=" << y << ", x=" << x << ")";
      throw InputError(source, s.str(),
                       std::string(heat ? "expected a heatmap value in [0, 1] (after the sigmoid)"
                                        : "expected a finite value within +-1e6") +
                           ", got " + std::to_string(v));
    }
  }
}

void Heads::Check(const std::string& source) const {
  if (decoded) {
    for (int i = 0; i < kNumHeads; ++i) {
      CPSIM_CHECK(Get(i).empty(), "decoded heads carry no maps");
    }
    return;  // the rows were validated when read (ReadTaoDecodedOutputs)
  }
  for (int i = 0; i < kNumHeads; ++i) CheckHeadTensor(Get(i), i, source);
  const int gh = transform.grid_height(), gw = transform.grid_width();
  for (int i = 0; i < kNumHeads; ++i) {
    const Tensor3f& t = Get(i);
    if (t.height() != gh || t.width() != gw) {
      throw InputError(source, std::string("head '") + kHeadNames[static_cast<size_t>(i)] + "'",
                       "expected the grid size " + std::to_string(gh) + "x" + std::to_string(gw) +
                           " (H x W) of the transform " + transform.ToString() + ", got shape " +
                           t.ShapeString());
    }
  }
}

bool Heads::operator==(const Heads& o) const {
  if (transform != o.transform) return false;
  if (static_cast<bool>(decoded) != static_cast<bool>(o.decoded)) return false;
  if (decoded && !(*decoded == *o.decoded)) return false;
  for (int i = 0; i < kNumHeads; ++i) {
    if (!(Get(i) == o.Get(i))) return false;
  }
  return true;
}

}  // namespace cpsim
