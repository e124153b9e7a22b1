// Pinhole intrinsics in the OpenCV camera frame (x right, y down, z forward).
//
// Pixel convention (used by the renderer, the projections and the heads alike):
// the CENTRE of pixel (col, row) = (0, 0) lies at continuous image coordinate
// (0, 0); pixel (c, r) covers [c - 1/2, c + 1/2] x [r - 1/2, r + 1/2]; the image
// spans [-1/2, W - 1/2] x [-1/2, H - 1/2]. This is OpenCV's convention
// (cv::projectPoints, cv::warpAffine) and hence CenterPose's. docs/frames.md.
#pragma once

#include <string>

#include "pipeline/core/types.h"

namespace cpsim {

struct Intrinsics {
  double fx = 0.0;  // focal length, pixels
  double fy = 0.0;
  double cx = 0.0;  // principal point, pixels (continuous coordinate, see above)
  double cy = 0.0;
  int width = 0;  // image size, pixels
  int height = 0;

  // The CenterPose/Objectron 600x800 portrait frame (docs/reference.md#annotation-format).
  static Intrinsics ObjectronPortrait();

  // Pixel coordinate of a camera-frame point; requires p.z() > 0 for meaning.
  Vec2 Project(const Vec3& p_cam) const {
    return {fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy};
  }
  // Direction (x, y, 1) of the ray through a pixel coordinate (z = 1 plane).
  Vec3 Unproject(const Vec2& px) const { return {(px.x() - cx) / fx, (px.y() - cy) / fy, 1.0}; }
  // True iff a continuous coordinate lies inside the image area [-1/2, W-1/2) x [-1/2, H-1/2).
  bool Contains(const Vec2& px) const {
    return px.x() >= -0.5 && px.x() < width - 0.5 && px.y() >= -0.5 && px.y() < height - 0.5;
  }
  // Normalised image coordinate (x / W, y / H), as the Objectron 2D metrics use.
  Vec2 Normalize(const Vec2& px) const { return {px.x() / width, px.y() / height}; }

  Mat3 K() const;

  // Throws InputError(source, key, ...) unless focal lengths are positive and
  // finite, the principal point finite and the size in [1, kMaxImageSide].
  void Check(const std::string& source = "", const std::string& key = "intrinsics") const;

  std::string ToString() const;
};

// Largest image side cpsim accepts (a guard against exhausting memory).
inline constexpr int kMaxImageSide = 16384;
// Largest pixel count cpsim accepts.
inline constexpr long long kMaxImagePixels = 64LL * 1024 * 1024;

}  // namespace cpsim
