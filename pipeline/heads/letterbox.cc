#include "pipeline/heads/letterbox.h"

#include <algorithm>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"

namespace cpsim {

std::string ResizeModeName(ResizeMode mode) {
  return mode == ResizeMode::kLetterbox ? "letterbox" : "stretch";
}

ResizeMode ParseResizeMode(const std::string& name, const std::string& source, const std::string& location) {
  if (name == "letterbox") return ResizeMode::kLetterbox;
  if (name == "stretch") return ResizeMode::kStretch;
  throw InputError(source, location, "expected 'letterbox' or 'stretch', got '" + name + "'");
}

LetterboxTransform::LetterboxTransform(int iw, int ih, int nw, int nh, ResizeMode mode)
    : image_width_(iw), image_height_(ih), input_width_(nw), input_height_(nh), mode_(mode) {
  const double sx = static_cast<double>(nw) / iw;
  const double sy = static_cast<double>(nh) / ih;
  if (mode == ResizeMode::kLetterbox) {
    scale_x_ = scale_y_ = std::min(sx, sy);
  } else {
    scale_x_ = sx;
    scale_y_ = sy;
  }
}

LetterboxTransform LetterboxTransform::Make(int image_width, int image_height, int input_width,
                                            int input_height, ResizeMode mode) {
  auto side = [](int v, const char* key) {
    if (v < 1 || v > kMaxImageSide) {
      throw InputError(
          "letterbox", std::string("key '") + key + "'",
          "expected an image side in [1, " + std::to_string(kMaxImageSide) + "], got " + std::to_string(v));
    }
  };
  auto input = [](int v, const char* key) {
    if (v < kInputMultiple || v > kMaxInputSide || v % kInputMultiple != 0) {
      throw InputError("letterbox", std::string("key '") + key + "'",
                       "expected a network input side that is a positive multiple of 32 and at most " +
                           std::to_string(kMaxInputSide) + ", got " + std::to_string(v));
    }
  };
  side(image_width, "image_width");
  side(image_height, "image_height");
  input(input_width, "input_width");
  input(input_height, "input_height");
  return LetterboxTransform(image_width, image_height, input_width, input_height, mode);
}

Vec2 LetterboxTransform::ImageToInput(const Vec2& p) const {
  return {scale_x_ * (p.x() - 0.5 * image_width_) + 0.5 * input_width_,
          scale_y_ * (p.y() - 0.5 * image_height_) + 0.5 * input_height_};
}

Vec2 LetterboxTransform::InputToImage(const Vec2& p) const {
  return {(p.x() - 0.5 * input_width_) / scale_x_ + 0.5 * image_width_,
          (p.y() - 0.5 * input_height_) / scale_y_ + 0.5 * image_height_};
}

cv::Mat LetterboxTransform::ImageToInputMatrix() const {
  cv::Mat m = cv::Mat::zeros(2, 3, CV_64F);
  m.at<double>(0, 0) = scale_x_;
  m.at<double>(0, 2) = 0.5 * input_width_ - scale_x_ * 0.5 * image_width_;
  m.at<double>(1, 1) = scale_y_;
  m.at<double>(1, 2) = 0.5 * input_height_ - scale_y_ * 0.5 * image_height_;
  return m;
}

cv::Mat LetterboxTransform::ImageToGridMatrix() const {
  cv::Mat m = ImageToInputMatrix();
  m /= static_cast<double>(kOutputStride);
  return m;
}

cv::Mat LetterboxTransform::GridToImageMatrix() const {
  cv::Mat m;
  cv::invertAffineTransform(ImageToGridMatrix(), m);
  return m;
}

bool LetterboxTransform::InGrid(const Vec2& g) const {
  return g.x() >= 0.0 && g.x() < grid_width() && g.y() >= 0.0 && g.y() < grid_height();
}

OrderedJson LetterboxTransform::ToJson() const {
  OrderedJson j;
  j["format"] = "cpsim-letterbox";
  j["version"] = 1;
  j["image_width"] = image_width_;
  j["image_height"] = image_height_;
  j["input_width"] = input_width_;
  j["input_height"] = input_height_;
  j["mode"] = ResizeModeName(mode_);
  return j;
}

LetterboxTransform LetterboxTransform::FromJson(const Json& j, const JsonPath& at) {
  if (!j.is_object()) at.Fail("a JSON object describing a letterbox transform");
  CheckKeys(j, {"format", "version", "image_width", "image_height", "input_width", "input_height", "mode"},
            at);
  if (GetString(Member(j, "format", at), at / "format") != "cpsim-letterbox") {
    (at / "format").Fail("\"cpsim-letterbox\"");
  }
  GetInt(Member(j, "version", at), at / "version", 1, 1);
  auto get = [&](const char* key, long long lo, long long hi) {
    return static_cast<int>(GetInt(Member(j, key, at), at / key, lo, hi));
  };
  const int iw = get("image_width", 1, kMaxImageSide);
  const int ih = get("image_height", 1, kMaxImageSide);
  const int nw = get("input_width", kInputMultiple, kMaxInputSide);
  const int nh = get("input_height", kInputMultiple, kMaxInputSide);
  if (nw % kInputMultiple != 0) (at / "input_width").Fail("a multiple of 32");
  if (nh % kInputMultiple != 0) (at / "input_height").Fail("a multiple of 32");
  const std::string mode = GetString(Member(j, "mode", at), at / "mode");
  if (mode != "letterbox" && mode != "stretch")
    (at / "mode").Fail("'letterbox' or 'stretch', got '" + mode + "'");
  return Make(iw, ih, nw, nh, mode == "letterbox" ? ResizeMode::kLetterbox : ResizeMode::kStretch);
}

std::string LetterboxTransform::ToString() const {
  std::ostringstream s;
  s << ResizeModeName(mode_) << " " << image_width_ << "x" << image_height_ << " -> " << input_width_ << "x"
    << input_height_ << " (grid " << grid_width() << "x" << grid_height() << ", scale " << scale_x_ << " x "
    << scale_y_ << ")";
  return s.str();
}

}  // namespace cpsim
