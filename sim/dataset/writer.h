// Writing one rendered frame into a dataset folder (layout: pipeline/core/dataset_index.h,
// docs/formats.md). Every file goes to a temporary name and is renamed into place;
// the annotation JSON is written last, so its presence marks a complete frame
// (what --resume relies on).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "sim/render/renderer.h"

namespace cpsim::sim {

enum class ExportFormat { kCpsim, kCenterPose, kDope };
// "cpsim", "centerpose", "dope"; throws InputError(source, key) otherwise.
ExportFormat ParseExportFormat(const std::string& name, const std::string& source = "--format");
std::string ExportFormatName(ExportFormat format);

struct WriteOptions {
  static constexpr int kPngFast = -1;

  // In addition to cpsim's own frames/ layout (always written, so every cpsim
  // command works on any dataset): centerpose/ or dope/ with NAME.png + NAME.json.
  ExportFormat format = ExportFormat::kCpsim;
  // PNG encoder setting: kPngFast (OpenCV's speed path: the SUB filter on every
  // row, zlib level 1, Z_RLE strategy), or a zlib level 0..9 with libpng's
  // adaptive per-row filter choice. kPngFast is the default: on rendered frames
  // it is 1.5x to 1.7x faster than level 1 and its files are no larger
  // (docs/performance.md, "File encoding").
  int png_compression = kPngFast;
  // Compression of the depth EXR: ZIP (zlib on 16-line blocks, the OpenEXR
  // default) or none. Float depth compresses poorly (about 1.8:1) and ZIP costs
  // 15 to 45 ms per frame; kNone writes 1.8x larger files in ~3 ms. Instance
  // ids and normals are always ZIP (ids compress ~200:1).
  enum class DepthCompression { kZip, kNone };
  DepthCompression depth_compression = DepthCompression::kZip;
  bool write_depth = true;     // NNNNNN.depth.exr, channel Z (float32 metres)
  bool write_instance = true;  // NNNNNN.id.exr, channel id (uint32)
  // Threads that encode and write one frame's files concurrently (PNG, each
  // EXR; 0 = all hardware threads). The bytes do not depend on it.
  int threads = 0;

  void Check() const;
};

// Encodes 8-bit RGB as PNG bytes (OpenCV imgcodecs); compression as WriteOptions::png_compression.
std::vector<std::uint8_t> EncodePng(const RenderedFrame& frame, int compression);

// "fast" -> WriteOptions::kPngFast, "0".."9" -> the level; throws InputError(source) otherwise.
int ParsePngCompression(const std::string& text, const std::string& source = "--png-compression");
// "zip", "none"; throws InputError(source) otherwise.
WriteOptions::DepthCompression ParseDepthCompression(const std::string& text,
                                                     const std::string& source = "--depth-compression");

// Writes the frame's files and its annotation (which gets the file names filled in).
// A frame rendered without pixels (RenderOptions::geometry_only: frame.rgb
// empty) gets its annotation alone: no PNG, no EXR, no export-layout files;
// its annotation names no image ("image.rgb", "depth", ... "", docs/formats.md).
void WriteFrame(const std::filesystem::path& dataset_dir, FrameAnnotation annotation,
                const RenderedFrame& frame, const WriteOptions& options);

// WriteFrame without the last step: writes the image files (and the export
// layout's files) and returns the annotation with the file names filled in,
// for the caller to write (WriteFrameAnnotation into frames/NNNNNN.json) when
// the frame may be marked complete.
FrameAnnotation WriteFrameFiles(const std::filesystem::path& dataset_dir, FrameAnnotation annotation,
                                const RenderedFrame& frame, const WriteOptions& options);

}  // namespace cpsim::sim
