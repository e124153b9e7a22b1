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
  // In addition to cpsim's own frames/ layout (always written, so every cpsim
  // command works on any dataset): centerpose/ or dope/ with NAME.png + NAME.json.
  ExportFormat format = ExportFormat::kCpsim;
  // zlib level of the PNG encoder, 0..9 (1 is ~3x faster than the default 3 at ~10%
  // larger files on rendered frames; see docs/performance.md).
  int png_compression = 1;
  bool write_depth = true;      // NNNNNN.depth.exr, channel Z (float32 metres)
  bool write_instance = true;   // NNNNNN.id.exr, channel id (uint32)

  void Check() const;
};

// Encodes 8-bit RGB as PNG bytes (OpenCV imgcodecs).
std::vector<std::uint8_t> EncodePng(const RenderedFrame& frame, int compression);

// Writes the frame's files and its annotation (which gets the file names filled in).
void WriteFrame(const std::filesystem::path& dataset_dir, FrameAnnotation annotation, const RenderedFrame& frame,
                const WriteOptions& options);

}  // namespace cpsim::sim
