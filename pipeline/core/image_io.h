// The one checked reader of image files that cpsim reads as data (a frame's
// RGB image, an overlay's background): docs/reliability.md, "Images are what the
// annotation says".
//
// In order: a bounded read (a regular file of at most kMaxImageBytes, never a
// device such as /dev/zero), the format named by the file's extension (.png must
// hold a PNG, .jpg/.jpeg a JPEG), the structural check of CheckEncodedImage (so
// that libpng/libjpeg never print their own lines), the decode, and the size the
// caller expects (the annotation's image size). Every failure is one InputError
// naming the file.
#pragma once

#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/core/annotation.h"

namespace cpsim {

// Decodes `file` as 8-bit BGR (3 channels). If expected_width/height are > 0 the
// image must have exactly that size. `what` names the image in messages.
cv::Mat ReadImageFileBgr(const std::filesystem::path& file, int expected_width = 0, int expected_height = 0,
                         const std::string& what = "an image");

// A frame's RGB image, DATASET/frames/<image.rgb>, at the annotation's image size.
// A frame without one (image.rgb empty: rendered without pixels) is one
// InputError naming its annotation and how to render the pixels.
cv::Mat ReadFrameRgb(const std::filesystem::path& dataset_root, const FrameAnnotation& frame);

}  // namespace cpsim
