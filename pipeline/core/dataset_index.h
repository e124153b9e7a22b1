// A cpsim dataset folder (docs/formats.md):
//   DIR/manifest.json       {"format": "cpsim-dataset", "version": 1, scene, category,
//                            seed, frame_count, ...}
//   DIR/scene.yaml          the fully resolved scene (defaults filled in, seed)
//   DIR/frames/NNNNNN.json  one FrameAnnotation per frame (NNNNNN = frame index, 6+ digits)
//   DIR/frames/NNNNNN.png   RGB (sRGB, 8 bit); .depth.exr, .id.exr, .normals.exr
// A suite folder holds several datasets as sub-folders and a suite.json listing them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"

namespace cpsim {

inline constexpr int kDatasetVersion = 1;

struct DatasetManifest {
  int version = kDatasetVersion;
  std::string scene;
  std::string category;
  unsigned long long seed = 0;
  long long frame_count = 0;
  std::string layout = "cpsim";               // also "centerpose" or "dope" for exports
  OrderedJson extra = OrderedJson::object();  // writer info (renderer settings, ...)
};

OrderedJson ToJson(const DatasetManifest& m);
DatasetManifest DatasetManifestFromJson(const Json& j, const JsonPath& at);

// File stem of a frame: zero-padded to 6 digits ("000042").
std::string FrameStem(long long frame_index);

struct DatasetIndex {
  std::filesystem::path root;
  DatasetManifest manifest;
  // Frame indices whose annotation exists, ascending.
  std::vector<long long> frames;

  std::filesystem::path AnnotationPath(long long frame_index) const;
  std::filesystem::path FramePath(long long frame_index, const std::string& suffix) const;
  // Reads frames/NNNNNN.json; InputError unless its frame_index is `frame_index`
  // (a copied or renamed file must not be evaluated as another frame).
  FrameAnnotation ReadFrame(long long frame_index) const;
};

// Opens a dataset; throws InputError if manifest.json is missing or invalid, or
// (when require_complete) if any of the manifest's frames is missing.
DatasetIndex OpenDataset(const std::filesystem::path& dir, bool require_complete = true);

// A dataset folder, or a suite folder whose suite.json lists dataset sub-folders:
// returns the datasets in listed order.
std::vector<DatasetIndex> OpenDatasets(const std::filesystem::path& dir, bool require_complete = true);

// Writes suite.json listing `datasets` (sub-folder names) atomically.
void WriteSuiteIndex(const std::filesystem::path& dir, const std::vector<std::string>& datasets);

}  // namespace cpsim
