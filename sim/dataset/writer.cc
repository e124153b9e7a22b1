#include "sim/dataset/writer.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/checksum.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/parallel.h"
#include "sim/dataset/export.h"

namespace fs = std::filesystem;

namespace cpsim::sim {

ExportFormat ParseExportFormat(const std::string& name, const std::string& source) {
  if (name == "cpsim") return ExportFormat::kCpsim;
  if (name == "centerpose") return ExportFormat::kCenterPose;
  if (name == "dope") return ExportFormat::kDope;
  throw InputError(source, "", "one of cpsim, centerpose, dope, got '" + name + "'");
}

std::string ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kCpsim:
      return "cpsim";
    case ExportFormat::kCenterPose:
      return "centerpose";
    case ExportFormat::kDope:
      return "dope";
  }
  return "cpsim";
}

void WriteOptions::Check() const {
  if (png_compression != kPngFast && (png_compression < 0 || png_compression > 9)) {
    throw InputError("write options", "png_compression",
                     "kPngFast or a zlib level in [0, 9], got " + std::to_string(png_compression));
  }
  if (threads < 0 || threads > 4096) {
    throw InputError("write options", "threads",
                     "a thread count in [0, 4096], got " + std::to_string(threads));
  }
}

int ParsePngCompression(const std::string& text, const std::string& source) {
  if (text == "fast") return WriteOptions::kPngFast;
  if (text.size() == 1 && text[0] >= '0' && text[0] <= '9') return text[0] - '0';
  throw InputError(source, "", "fast or a zlib level 0..9, got '" + text + "'");
}

WriteOptions::DepthCompression ParseDepthCompression(const std::string& text, const std::string& source) {
  if (text == "zip") return WriteOptions::DepthCompression::kZip;
  if (text == "none") return WriteOptions::DepthCompression::kNone;
  throw InputError(source, "", "one of zip, none, got '" + text + "'");
}

std::vector<std::uint8_t> EncodePng(const RenderedFrame& frame, int compression) {
  CPSIM_CHECK(frame.rgb.size() == static_cast<size_t>(frame.width) * frame.height * 3, "rgb size");
  CPSIM_CHECK(compression == WriteOptions::kPngFast || (compression >= 0 && compression <= 9),
              "EncodePng: compression " + std::to_string(compression));
  cv::Mat rgb(frame.height, frame.width, CV_8UC3, const_cast<std::uint8_t*>(frame.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> bytes;
  // OpenCV 4.6: without IMWRITE_PNG_COMPRESSION its encoder sets the SUB
  // filter and zlib level 1 (Z_BEST_SPEED); IMWRITE_PNG_COMPRESSION L sets
  // level L, libpng's adaptive filters and the default strategy. The test
  // Writer.PngFastUsesTheSubFilterAtLevelOne reads both back from the bytes.
  const std::vector<int> params =
      compression == WriteOptions::kPngFast
          ? std::vector<int>{cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE}
          : std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, compression};
  CPSIM_CHECK(cv::imencode(".png", bgr, bytes, params), "PNG encoding failed");
  return bytes;
}

void WriteFrame(const fs::path& dir, FrameAnnotation annotation, const RenderedFrame& frame,
                const WriteOptions& options) {
  const FrameAnnotation named = WriteFrameFiles(dir, std::move(annotation), frame, options);
  // Last: the annotation marks the frame complete.
  WriteFrameAnnotation(dir / "frames" / (FrameStem(named.frame_index) + ".json"), named);
}

namespace {

// The normals EXR of a frame: channels N.X, N.Y, N.Z (camera frame).
ExrImage NormalsExr(const RenderedFrame& frame) {
  ExrImage normals;
  normals.width = frame.width;
  normals.height = frame.height;
  const size_t n = static_cast<size_t>(frame.width) * frame.height;
  for (int c = 0; c < 3; ++c) {
    ExrChannel ch{std::string("N.") + "XYZ" [c], ExrChannel::Type::kFloat, std::vector<float>(n), {}};
    for (size_t i = 0; i < n; ++i) ch.f[i] = frame.normals[3 * i + c];
    normals.channels.push_back(std::move(ch));
  }
  return normals;
}

}  // namespace

FrameAnnotation WriteFrameFiles(const fs::path& dir, FrameAnnotation annotation, const RenderedFrame& frame,
                                const WriteOptions& options) {
  const std::string stem = FrameStem(annotation.frame_index);
  const fs::path frames = dir / "frames";
  // A frame rendered without pixels (geometry_only) gets its annotation alone:
  // no image file at all (its pictures come with --resume, every file then).
  const bool has_rgb = !frame.rgb.empty();
  annotation.rgb_file = has_rgb ? stem + ".png" : std::string();
  annotation.depth_file = has_rgb && options.write_depth ? stem + ".depth.exr" : std::string();
  annotation.instance_file = has_rgb && options.write_instance ? stem + ".id.exr" : std::string();
  annotation.normals_file = has_rgb && !frame.normals.empty() ? stem + ".normals.exr" : std::string();
  // The image files are independent: encoded and written concurrently (the
  // costly ones first), each through its own temporary name. The annotation
  // comes after all of them, so a frame is never marked complete early.
  std::string png_bytes;
  enum Task { kDepth, kPng, kIds, kNormals, kTasks };
  // Each task's file CRC-32 (annotation "image.crc32"), filled in by the task.
  std::uint32_t crc[kTasks] = {};
  auto write = [&](Task task, const std::string& name, const std::string& bytes) {
    crc[task] = Crc32(bytes);
    WriteFileAtomic(frames / name, bytes);
  };
  ParallelFor(kTasks, options.threads, [&](long long task) {
    switch (task) {
      case kDepth:
        if (!annotation.depth_file.empty()) {
          ExrImage depth;
          depth.width = frame.width;
          depth.height = frame.height;
          depth.compress = options.depth_compression == WriteOptions::DepthCompression::kZip;
          depth.channels.push_back(ExrChannel{"Z", ExrChannel::Type::kFloat, frame.depth, {}});
          write(kDepth, annotation.depth_file, EncodeExr(depth, (frames / annotation.depth_file).string()));
        }
        break;
      case kPng: {
        if (!has_rgb) break;
        const std::vector<std::uint8_t> png = EncodePng(frame, options.png_compression);
        png_bytes.assign(png.begin(), png.end());
        write(kPng, annotation.rgb_file, png_bytes);
        break;
      }
      case kIds:
        if (!annotation.instance_file.empty()) {
          ExrImage ids;
          ids.width = frame.width;
          ids.height = frame.height;
          ids.channels.push_back(ExrChannel{"id", ExrChannel::Type::kUint, {}, frame.instance_id});
          write(kIds, annotation.instance_file, EncodeExr(ids, (frames / annotation.instance_file).string()));
        }
        break;
      default:
        if (!annotation.normals_file.empty()) {
          write(kNormals, annotation.normals_file,
                EncodeExr(NormalsExr(frame), (frames / annotation.normals_file).string()));
        }
        break;
    }
  });
  annotation.file_crc32.clear();
  if (has_rgb) annotation.file_crc32["rgb"] = crc[kPng];
  if (!annotation.depth_file.empty()) annotation.file_crc32["depth"] = crc[kDepth];
  if (!annotation.instance_file.empty()) annotation.file_crc32["instance"] = crc[kIds];
  if (!annotation.normals_file.empty()) annotation.file_crc32["normals"] = crc[kNormals];
  if (options.format != ExportFormat::kCpsim && has_rgb) {
    const bool cp = options.format == ExportFormat::kCenterPose;
    const fs::path export_dir = dir / (cp ? "centerpose" : "dope");
    WriteFileAtomic(export_dir / (stem + ".png"), png_bytes);
    const OrderedJson j =
        cp ? ToCenterPoseJson(annotation) : DopeJsonFromAnnotation(annotation, stem + ".png");
    WriteFileAtomic(export_dir / (stem + ".json"), DumpJson(j));
  }
  return annotation;
}

}  // namespace cpsim::sim
