#include "pipeline/heads/tensor.h"

#include <algorithm>

#include "pipeline/core/error.h"

namespace cpsim {

Tensor3f::Tensor3f(int channels, int height, int width, float fill)
    : channels_(channels), height_(height), width_(width) {
  CPSIM_CHECK(channels >= 0 && height >= 0 && width >= 0, "negative tensor size");
  data_.assign(static_cast<size_t>(channels) * static_cast<size_t>(height) * static_cast<size_t>(width),
               fill);
}

void Tensor3f::Fill(float value) { std::fill(data_.begin(), data_.end(), value); }

std::string Tensor3f::ShapeString() const {
  return "(" + std::to_string(channels_) + ", " + std::to_string(height_) + ", " + std::to_string(width_) +
         ")";
}

}  // namespace cpsim
