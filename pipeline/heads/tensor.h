// Tensor3f: a channel-first (C, H, W) float32 tensor with contiguous storage,
// the layout of one network head for one image (CenterNet/CenterPose's NCHW
// output with the batch dimension dropped). Element (c, y, x) lives at
// data()[(c * H + y) * W + x]; y is the grid row, x the grid column.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace cpsim {

class Tensor3f {
 public:
  Tensor3f() = default;
  // A (channels, height, width) tensor filled with `fill`. Sizes must be >= 0;
  // a tensor with any zero size is empty.
  Tensor3f(int channels, int height, int width, float fill = 0.0f);

  int channels() const { return channels_; }
  int height() const { return height_; }
  int width() const { return width_; }
  // Number of elements C * H * W.
  size_t size() const { return data_.size(); }
  bool empty() const { return data_.empty(); }
  // Elements per channel plane (H * W).
  size_t plane_size() const { return static_cast<size_t>(height_) * static_cast<size_t>(width_); }

  float* data() { return data_.data(); }
  const float* data() const { return data_.data(); }
  // Start of channel c's H x W plane (row-major).
  float* channel(int c) { return data_.data() + static_cast<size_t>(c) * plane_size(); }
  const float* channel(int c) const { return data_.data() + static_cast<size_t>(c) * plane_size(); }

  // Unchecked element access (callers keep indices in range).
  float& at(int c, int y, int x) { return data_[Offset(c, y, x)]; }
  float at(int c, int y, int x) const { return data_[Offset(c, y, x)]; }

  void Fill(float value);
  bool SameShape(const Tensor3f& other) const {
    return channels_ == other.channels_ && height_ == other.height_ && width_ == other.width_;
  }
  // Bitwise-identical shape and values (NaN never compares equal).
  bool operator==(const Tensor3f& other) const { return SameShape(other) && data_ == other.data_; }

  // "(C, H, W)".
  std::string ShapeString() const;

 private:
  size_t Offset(int c, int y, int x) const {
    return (static_cast<size_t>(c) * static_cast<size_t>(height_) + static_cast<size_t>(y)) *
               static_cast<size_t>(width_) +
           static_cast<size_t>(x);
  }

  int channels_ = 0;
  int height_ = 0;
  int width_ = 0;
  std::vector<float> data_;
};

}  // namespace cpsim
