// Where heads come from, for the CLI and the pipeline (docs/heads.md,
// "Head sources"): a spec string, parsed strictly, names one of
//   "oracle"            exact training targets (oracle.h)
//   "synthetic"         the synthetic network, preset "typical" (synthetic_network.h)
//   "synthetic:PRESET"  ... with PRESET in oracle, clean, typical, hard
//   "synthetic:FILE"    ... with the preset read from a preset file (a path holding
//                       a '/' or ending in .yaml / .yml; synthetic_network.h)
//   "npy:DIR"           head files written by numpy or --dump-heads (npy_io.h)
//   "onnx:MODEL"        an ONNX model run by OpenCV dnn on the frame's image (onnx_model.h)
// and MakeHeadSource turns it into an object producing Heads per frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/heads/heads.h"
#include "pipeline/heads/oracle.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {

struct HeadSourceSpec {
  enum class Kind { kOracle, kSynthetic, kNpy, kOnnx };
  Kind kind = Kind::kOracle;
  std::string preset;                 // kSynthetic: the preset name ("" when preset_file is set)
  std::filesystem::path preset_file;  // kSynthetic: a preset file (synthetic:FILE), or empty
  std::filesystem::path path;         // kNpy: the folder; kOnnx: the model file

  // Canonical text ("synthetic:typical", "npy:/data/heads", ...).
  std::string ToString() const;
};

// Parses a spec; throws InputError(source, "'<text>'", expectation) for an
// unknown kind, an unknown preset, an empty path or extra text after "oracle".
HeadSourceSpec ParseHeadSourceSpec(const std::string& text, const std::string& source = "--heads");

struct HeadSourceOptions {
  int input_width = 512;   // network input (oracle/synthetic/onnx; npy without transform.json)
  int input_height = 512;  // multiple of 32
  ResizeMode resize = ResizeMode::kLetterbox;  // pre-processing the heads correspond to
  std::string synthetic_overrides;             // "key=value,..." applied over the synthetic preset
  std::uint64_t seed = 0;                      // synthetic network seed (an override "seed=" wins)
  OracleOptions oracle;                        // oracle encoder settings (oracle and synthetic)

  // Throws InputError("head source options", "key '<field>'", ...).
  void Check() const;
  // The transform for an image of the given size under these options.
  LetterboxTransform TransformFor(int image_width, int image_height) const;
};

// What a source needs for one frame.
struct HeadRequest {
  const FrameAnnotation* annotation = nullptr;  // oracle, synthetic: required; npy: its image size
                                                // gives the default transform
  const cv::Mat* image_bgr = nullptr;           // onnx: required (8-bit BGR)
  std::string dataset;                          // npy: sub-folder lookup (see HeadsDumpDir)
  long long frame_index = 0;                    // npy: sub-folder lookup
};

class HeadSource {
 public:
  virtual ~HeadSource() = default;
  // Heads for one frame (validated). Throws InputError when the request lacks
  // what this source needs or its files are bad. Thread-safe.
  virtual Heads Produce(const HeadRequest& request) const = 0;
  // True iff Produce needs request.image_bgr (onnx).
  virtual bool NeedsImage() const { return false; }
  // Provenance for prediction metadata: {"spec": ..., settings...}.
  virtual OrderedJson Info() const = 0;
};

// The synthetic network's options of a kSynthetic spec under `options`: the
// preset (or the preset file, read now), then the head seed and encoder
// settings, then the synthetic overrides. What the synthetic source runs.
SyntheticNetworkOptions SyntheticOptionsFor(const HeadSourceSpec& spec, const HeadSourceOptions& options);

// Builds the source. Loads the ONNX model / checks the npy folder exists now,
// so that a bad spec fails before any frame is processed.
std::unique_ptr<HeadSource> MakeHeadSource(const HeadSourceSpec& spec, const HeadSourceOptions& options);

// The folder holding one frame's head files under a dump root:
// ROOT/<dataset>/<FrameStem(frame_index)> (what --dump-heads should write).
// The npy source looks, in order, for ROOT/<dataset>/<stem>/, ROOT/<stem>/, and
// ROOT itself if it holds hm.npy (one head set used for every frame).
std::filesystem::path HeadsDumpDir(const std::filesystem::path& root, const std::string& dataset,
                                   long long frame_index);

}  // namespace cpsim
