#include "pipeline/core/image_io.h"

#include <algorithm>
#include <cctype>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/checksum.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_file_check.h"

namespace cpsim {

namespace {

std::string LowerExtension(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// ReadImageFileBgr on the bytes of `file`, already read.
cv::Mat DecodeImageFileBgr(const std::string& bytes, const std::filesystem::path& file, int expected_width,
                           int expected_height, const std::string& what) {
  const std::string shown = DisplayPath(file);
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const bool is_png = bytes.size() >= 8 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G';
  const bool is_jpeg = bytes.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF;
  const std::string ext = LowerExtension(file);
  if (ext == ".png" && !is_png) {
    throw InputError(shown, "byte 0",
                     what + " in PNG format, as its name says (" +
                         (is_jpeg ? std::string("it holds a JPEG") : std::string("no PNG signature")) + ")");
  }
  if ((ext == ".jpg" || ext == ".jpeg") && !is_jpeg) {
    throw InputError(shown, "byte 0", what + " in JPEG format, as its name says (no JPEG marker)");
  }
  if (!is_png && !is_jpeg) throw InputError(shown, "byte 0", what + " as a PNG or JPEG file");
  CheckEncodedImage(bytes, shown);
  cv::Mat image;
  try {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                         cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) throw InputError(shown, "", what + " that decodes (the decoder refused its pixel data)");
  if ((expected_width > 0 && image.cols != expected_width) ||
      (expected_height > 0 && image.rows != expected_height)) {
    throw InputError(shown, "",
                     what + " of " + std::to_string(expected_width) + "x" + std::to_string(expected_height) +
                         " pixels, as the annotation says (it is " + std::to_string(image.cols) + "x" +
                         std::to_string(image.rows) + ")");
  }
  return image;
}

}  // namespace

cv::Mat ReadImageFileBgr(const std::filesystem::path& file, int expected_width, int expected_height,
                         const std::string& what) {
  return DecodeImageFileBgr(ReadFileBytes(file, kMaxImageBytes, what + " file"), file, expected_width,
                            expected_height, what);
}

void CheckFrameFileCrc(const FrameAnnotation& frame, const std::string& key, const std::string& bytes,
                       const std::filesystem::path& file) {
  const auto it = frame.file_crc32.find(key);
  if (it == frame.file_crc32.end()) return;
  const std::uint32_t crc = Crc32(bytes);
  if (crc == it->second) return;
  throw InputError(
      DisplayPath(file), "",
      "the bytes the annotation records (image.crc32." + key + " = " + Crc32Hex(it->second) +
          "), but the file's CRC-32 is " + Crc32Hex(crc) +
          ": it was replaced or changed after cpsim wrote it (another frame's file, a re-encoding)");
}

cv::Mat ReadFrameRgb(const std::filesystem::path& dataset_root, const FrameAnnotation& frame) {
  if (frame.rgb_file.empty()) {
    // A frame rendered without pixels (ground truth only): refused here, the
    // one place every pixel reader goes through, before any file is touched.
    throw InputError(
        DisplayPath(dataset_root / "frames" / (FrameStem(frame.frame_index) + ".json")), "key 'image.rgb'",
        "a frame with an RGB image (it was rendered without pixels; 'cpsim render --scene DATASET/scene.yaml "
        "--frames N --out DATASET --resume', N the manifest's frame_count, renders them)");
  }
  return ReadFrameRgbFile(dataset_root / "frames" / frame.rgb_file, frame);
}

cv::Mat ReadFrameRgbFile(const std::filesystem::path& file, const FrameAnnotation& frame) {
  const std::string what = "the frame's rgb image";
  const std::string bytes = ReadFileBytes(file, kMaxImageBytes, what + " file");
  // Decoded first: a file that is no image, or of another size, says so; one
  // that decodes at the right size but is not the file written is refused by
  // its CRC-32.
  cv::Mat image = DecodeImageFileBgr(bytes, file, frame.intrinsics.width, frame.intrinsics.height, what);
  CheckFrameFileCrc(frame, "rgb", bytes, file);
  return image;
}

ExrImage ReadFrameExr(const std::filesystem::path& dataset_root, const FrameAnnotation& frame,
                      const std::string& key) {
  CPSIM_CHECK(key != "rgb", "ReadFrameExr: the rgb image is a PNG (ReadFrameRgb)");
  const std::string& name = ImageFileName(frame, key);
  if (name.empty()) {
    throw InputError(DisplayPath(dataset_root / "frames" / (FrameStem(frame.frame_index) + ".json")),
                     "key 'image." + key + "'", "a " + key + " image (the frame has none)");
  }
  const std::filesystem::path file = dataset_root / "frames" / name;
  const std::string bytes = ReadFileBytes(file, kMaxImageBytes, "an existing OpenEXR file");
  ExrImage image = DecodeExr(bytes.data(), bytes.size(), file.string());
  if (image.width != frame.intrinsics.width || image.height != frame.intrinsics.height) {
    throw InputError(DisplayPath(file), "",
                     "an EXR image of " + std::to_string(frame.intrinsics.width) + "x" +
                         std::to_string(frame.intrinsics.height) + " pixels, as the annotation says (it is " +
                         std::to_string(image.width) + "x" + std::to_string(image.height) + ")");
  }
  CheckFrameFileCrc(frame, key, bytes, file);
  return image;
}

}  // namespace cpsim
