// LetterboxTransform: the map between image pixels, network-input pixels and
// output-grid cells (docs/reference.md#letterbox), carried with every head set so that a decoder
// can never assume a letterbox while the image was stretched (or vice versa).
//
// Coordinates follow pipeline/core/camera.h: the CENTRE of pixel (0, 0) is at
// (0, 0), in the image, in the network input and in the grid alike. With image
// size (W, H), input size (Wi, Hi) and scales (sx, sy):
//
//   input = (sx (x - W/2) + Wi/2,  sy (y - H/2) + Hi/2)        (image -> input)
//   grid  = input / 4                                           (stride 4)
//
// i.e. the point (W/2, H/2) goes to the input centre (Wi/2, Hi/2) with no
// half-pixel correction, exactly as CenterPose's get_affine_transform with
// c = (W/2, H/2). Modes:
//   letterbox: sx = sy = min(Wi / W, Hi / H): uniform scale, the whole image
//              fits, centred, black border. For a square 512 input this is
//              CenterPose's s = max(W, H), x' = (512/s)(x - c_x) + 256, and on
//              the 128 grid x_g = (128/s)(x - c_x) + 64, inverse
//              x = c_x + (x_g - 64) s / 128.
//   stretch:   sx = Wi / W, sy = Hi / H: independent scales, no border.
// The input size is any multiple of 32 (square or not); the grid is input / 4.
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "pipeline/core/json_io.h"
#include "pipeline/core/types.h"

namespace cpsim {

// Output stride of CenterPose's DLA-34 backbone: grid = input / 4.
inline constexpr int kOutputStride = 4;
// Network input sides must be multiples of this (the backbone's total stride).
inline constexpr int kInputMultiple = 32;
// CenterPose's network input side.
inline constexpr int kCenterPoseInputSize = 512;

enum class ResizeMode { kLetterbox, kStretch };
// "letterbox" / "stretch".
std::string ResizeModeName(ResizeMode mode);
// Throws InputError(source, location, ...) for anything else.
ResizeMode ParseResizeMode(const std::string& name, const std::string& source, const std::string& location);

class LetterboxTransform {
 public:
  // CenterPose's 512x512 letterbox of a 512x512 image (identity scale).
  LetterboxTransform() : LetterboxTransform(Make(512, 512)) {}

  // Validated constructor; throws InputError (source "letterbox") naming the
  // violated field: image sides in [1, kMaxImageSide], input sides positive
  // multiples of 32 and at most 8192.
  static LetterboxTransform Make(int image_width, int image_height, int input_width = kCenterPoseInputSize,
                                 int input_height = kCenterPoseInputSize,
                                 ResizeMode mode = ResizeMode::kLetterbox);
  // CenterPose's default: 512x512 letterbox.
  static LetterboxTransform CenterPose(int image_width, int image_height) {
    return Make(image_width, image_height);
  }

  int image_width() const { return image_width_; }
  int image_height() const { return image_height_; }
  int input_width() const { return input_width_; }
  int input_height() const { return input_height_; }
  int grid_width() const { return input_width_ / kOutputStride; }
  int grid_height() const { return input_height_ / kOutputStride; }
  ResizeMode mode() const { return mode_; }
  // Input pixels per image pixel along x and y.
  double scale_x() const { return scale_x_; }
  double scale_y() const { return scale_y_; }

  // Point maps, continuous coordinates (convention above). Exact inverses.
  Vec2 ImageToInput(const Vec2& p) const;
  Vec2 InputToImage(const Vec2& p) const;
  Vec2 ImageToGrid(const Vec2& p) const { return ImageToInput(p) / kOutputStride; }
  Vec2 GridToImage(const Vec2& p) const { return InputToImage(p * kOutputStride); }
  static Vec2 InputToGrid(const Vec2& p) { return p / kOutputStride; }
  static Vec2 GridToInput(const Vec2& p) { return p * kOutputStride; }

  // 2x3 CV_64F matrices (dst = M [x; y; 1]); ImageToInputMatrix is what
  // cv::warpAffine(image, input, M, {Wi, Hi}, INTER_LINEAR, BORDER_CONSTANT, 0)
  // takes to build the network input (CenterPose's trans_input).
  cv::Mat ImageToInputMatrix() const;
  cv::Mat ImageToGridMatrix() const;
  cv::Mat GridToImageMatrix() const;

  // True iff 0 <= x < grid_width and 0 <= y < grid_height (CenterPose's test
  // for a keypoint "inside the output grid").
  bool InGrid(const Vec2& grid_point) const;

  // {"format": "cpsim-letterbox", "version": 1, "image_width", "image_height",
  //  "input_width", "input_height", "mode"} (docs/heads.md).
  OrderedJson ToJson() const;
  // Strict: unknown keys, a wrong format/version or invalid sizes throw
  // InputError naming the file and key.
  static LetterboxTransform FromJson(const Json& j, const JsonPath& at);

  bool operator==(const LetterboxTransform& o) const {
    return image_width_ == o.image_width_ && image_height_ == o.image_height_ &&
           input_width_ == o.input_width_ && input_height_ == o.input_height_ && mode_ == o.mode_;
  }
  bool operator!=(const LetterboxTransform& o) const { return !(*this == o); }
  // "letterbox 640x480 -> 512x512 (grid 128x128, scale 0.8 x 0.8)".
  std::string ToString() const;

 private:
  LetterboxTransform(int iw, int ih, int nw, int nh, ResizeMode mode);

  int image_width_ = 0;
  int image_height_ = 0;
  int input_width_ = 0;
  int input_height_ = 0;
  ResizeMode mode_ = ResizeMode::kLetterbox;
  double scale_x_ = 1.0;
  double scale_y_ = 1.0;
};

// Largest network input side accepted.
inline constexpr int kMaxInputSide = 8192;

}  // namespace cpsim
