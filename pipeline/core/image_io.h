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
#include "pipeline/core/exr_io.h"

namespace cpsim {

// Decodes `file` as 8-bit BGR (3 channels). If expected_width/height are > 0 the
// image must have exactly that size. `what` names the image in messages.
cv::Mat ReadImageFileBgr(const std::filesystem::path& file, int expected_width = 0, int expected_height = 0,
                         const std::string& what = "an image");

// A frame's RGB image, DATASET/frames/<image.rgb>, at the annotation's image size.
// A frame without one (image.rgb empty: rendered without pixels) is one
// InputError naming its annotation and how to render the pixels. When the
// annotation records the file's CRC-32 (image.crc32.rgb), the file must have
// it: another picture (of another frame, re-encoded) is refused, not used.
cv::Mat ReadFrameRgb(const std::filesystem::path& dataset_root, const FrameAnnotation& frame);
// The same checks of the frame's RGB image at `file` (an annotation read
// outside its dataset: `cpsim show FRAME.json`); frame.rgb_file must be set.
cv::Mat ReadFrameRgbFile(const std::filesystem::path& file, const FrameAnnotation& frame);

// A frame's EXR image of `key` ("depth", "instance" or "normals"),
// DATASET/frames/<image.KEY>, checked as ReadFrameRgb checks the RGB image:
// named by the annotation (else one InputError naming key 'image.KEY'), its
// recorded CRC-32 if any, and the annotation's image size.
ExrImage ReadFrameExr(const std::filesystem::path& dataset_root, const FrameAnnotation& frame,
                      const std::string& key);

// Throws InputError naming `file` unless `bytes` have the CRC-32 the
// annotation records for its image file `key` (none recorded: no check).
void CheckFrameFileCrc(const FrameAnnotation& frame, const std::string& key, const std::string& bytes,
                       const std::filesystem::path& file);

}  // namespace cpsim
