// Rendering a dataset: every frame is a pure function of (scene, seed, frame
// index), so frames can be rendered in any order, by any number of processes
// (shards), resumed after an interruption, and merged into exactly the folder
// one machine would have made (docs/datasets.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/shard.h"
#include "sim/dataset/ground_truth.h"
#include "sim/dataset/writer.h"
#include "sim/scene/scene_spec.h"

namespace cpsim::sim {

// Shard I of N owns the frames with index % N == I (pipeline/core/shard.h).
using ::cpsim::Shard;

enum class ProgressMode {
  kAuto,   // a bar on a terminal, plain lines otherwise
  kBar,    // one self-updating line: frames done, frames/s, ETA
  kLines,  // a line every 5 s and at the end (for logs)
  kNone,
};
ProgressMode ParseProgressMode(const std::string& name, const std::string& source = "--progress");

struct RenderJobOptions {
  std::filesystem::path out;          // dataset folder
  long long frames = 0;               // frames 0 .. frames-1, [1, kMaxFrames]
  std::optional<std::uint64_t> seed;  // overrides the scene's seed
  int threads = 0;      // renderer and file-writer threads (0 = all); output does not depend on it
  Shard shard;          // which frames this process renders
  bool resume = false;  // keep complete frames of an existing folder, render the rest
  bool force = false;   // replace an existing non-empty folder
  WriteOptions write;   // formats and encoder settings (its threads: replaced by `threads`)
  GroundTruthOptions ground_truth;
  ProgressMode progress = ProgressMode::kAuto;
  std::ostream* log = nullptr;  // progress output (nullptr = std::cerr)
  std::string label;            // progress label (default: the scene name)
  // Shade RGB pixels and write the image files. false: only the pixel-centre
  // pass and the ground truth; each frame is its annotation alone (it names no
  // image file) and the manifest says "images": "partial" (docs/formats.md).
  // A later run with images and --resume renders the missing images: the
  // same bytes as a render with images from the start.
  bool images = true;
  // With resume: render (with images) only these frames, in any state, and
  // leave every other frame as it is, unverified (what `cpsim run` uses to
  // add the pictures its report shows). Empty: every frame of the shard.
  std::vector<long long> only_frames;

  void Check() const;
};

inline constexpr long long kMaxFrames = 10000000;

struct RenderJobResult {
  long long rendered = 0;  // frames rendered by this call
  long long skipped = 0;   // complete frames kept (--resume)
  double seconds = 0.0;
};

// The manifest of a dataset of `spec` (seed already resolved) with `frames` frames.
// Its extra.encoding records the encoder settings of `write`. images_partial:
// extra.images = "partial" (some frames may have no RGB image yet).
DatasetManifest MakeManifest(const SceneSpec& spec, std::uint64_t seed, long long frames,
                             const WriteOptions& write, bool images_partial = false);

// True when the manifest says that some frames may have no RGB image.
bool ManifestImagesPartial(const DatasetManifest& manifest);

// Throws InputError unless frame `frame_index` of the dataset at `dir` is
// complete and what its files say: the annotation parses (the strict reader)
// and names this frame, and every image it lists (rgb PNG, depth / id / normals
// EXR) reads and has the annotated size. What --resume and merge check of each
// frame they keep. Returns the annotation (its rgb_file is empty for a frame
// rendered without pixels).
FrameAnnotation VerifyDatasetFrame(const std::filesystem::path& dir, long long frame_index);

// Renders the shard's frames of the dataset into options.out. An existing
// non-empty folder is an InputError unless --force (replaced), --resume, or it
// is a dataset with the same manifest being filled by several shards. With
// --resume (or a shared shard folder) a kept frame without an RGB image is
// rendered again with pixels when options.images.
//
// Several frames are in flight at once: with T threads and F frames to render,
// min(T, F) frames are traced side by side, each on T / min(T, F) threads, and
// each worker encodes and writes its own frame's files; the annotations (which
// mark frames complete) are still written in frame order. The bytes do not
// depend on T.
RenderJobResult RenderDataset(const SceneSpec& spec, const RenderJobOptions& options);

// Renders one frame completely (sample, render, ground truth) without writing.
// images false: the pixel-centre pass only (frame.rgb empty); depth, ids,
// normals and the annotation are the same bytes as with images.
struct RenderedDatasetFrame {
  FrameAnnotation annotation;
  RenderedFrame frame;
};
RenderedDatasetFrame RenderOneFrame(const SceneSpec& spec, std::uint64_t seed, long long frame_index,
                                    int threads, const GroundTruthOptions& gt_options = {},
                                    bool images = true);

// Merges shard folders (each a dataset with the same manifest) into `out`:
// verifies the manifests agree and that every frame is present exactly once.
void MergeDatasets(const std::vector<std::filesystem::path>& shards, const std::filesystem::path& out,
                   bool force);

}  // namespace cpsim::sim
