// Synthetic network: a documented, seeded error model that turns ground truth
// into CenterPose heads the way a trained network errs, so that decoding
// strategies, PnP and metrics can be compared under control
// (docs/synthetic-network.md explains every term, its preset values and why it
// mimics a real network).
//
// Pipeline (COLMAP's "synthesize exact data, then apply a separately configured
// noise model"): OracleTargets (oracle.h) -> per-object perturbation -> false
// positives -> PaintTargets -> background heatmap noise. Preset "oracle" is the
// oracle encoder exactly (bit for bit).
//
// Randomness: each term of each object draws from its own Rng seeded by
// SeedFor(seed, "synthetic.<term>", {HashString(scene), frame seed, frame index,
// instance id}), with a fixed number of draws whatever the parameter values, so
// changing one term's parameter never changes another term's errors, and the
// output does not depend on the order or thread in which frames are produced.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/heads/heads.h"
#include "pipeline/heads/oracle.h"

namespace cpsim {

// Every error term has one parameter here; all are settable by name from a
// "key=value,key=value" override string (the names are the field names).
// Units: "grid px" = cells of the output grid; "size" = max(w, h) of the
// object's clipped 2D box in grid px; visible fraction v and truncation
// fraction are the annotation's. Defaults are the "typical" preset.
struct SyntheticNetworkOptions {
  std::uint64_t seed = 0;  // error-model seed (combined with scene, frame, object)

  // --- Centre misses: P(miss) = 1 - (1-base)(1-occluded (1-v))(1-truncated trunc)(1-small s),
  //     s = clamp(1 - sqrt(w h) / small_size, 0, 1).
  double miss_base = 0.03;      // miss probability of a fully visible large object, [0, 1]
  double miss_occluded = 0.5;   // weight of (1 - visible fraction), [0, 1]
  double miss_truncated = 0.3;  // weight of the truncation fraction, [0, 1]
  double miss_small = 0.3;      // weight of smallness s, [0, 1]
  double small_size = 8.0;      // box size (sqrt(w h), grid px) below which an object counts as small, > 0

  // --- Confidence (centre peak height): clamp(mean - occluded (1-v) + sigma N(0,1), score_min, 1).
  double score_mean = 0.75;     // peak height of a fully visible object, [0, 1]
  double score_occluded = 0.3;  // lowered by this times (1 - visible fraction), [0, 1]
  double score_sigma = 0.08;    // Gaussian spread of the peak height, [0, 1]
  double score_min = 0.02;      // lower clamp, [0, 1]

  // --- Centre peak position and box size.
  double center_sigma = 0.4;  // centre error, grid px per axis (box centre moves by it; the
                              // displacement keypoints move with the integer peak cell), [0, 16]
  double wh_sigma = 0.08;     // log-normal relative error of wh, [0, 2]

  // --- Displacement (hps) error proportional to object size.
  double disp_sigma = 0.03;  // per-axis std of each displacement keypoint, fraction of size, [0, 1]

  // --- Vertex heatmaps (hm_hp).
  double vertex_sigma = 0.5;           // heatmap keypoint position error, grid px per axis, [0, 16]
  double vertex_score_mean = 0.7;      // peak height of an unflagged corner, [0, 1]
  double vertex_score_sigma = 0.1;     // its Gaussian spread, [0, 1]
  double missing_base = 0.03;          // P(no peak) for an unflagged corner, [0, 1]
  double missing_occluded = 0.5;       // P(no peak) for a corner occluded by another object, [0, 1]
  double missing_self_occluded = 0.3;  // ... hidden by the object itself, [0, 1]
  double missing_unsupported =
      0.3;  // ... not on the object's surface (KeypointFlags::supported false), [0, 1]
  double outside_peak =
      0.1;  // P(a weak peak anyway) for a corner outside the image but inside the grid, [0, 1]
  double weak_factor = 0.6;  // peak height multiplier of flagged corners that keep a peak, [0, 1]

  // --- Relative dims: metric dims times exp(N(0, s_a^2)),
  //     s_a = dims_sigma * min(4, (max dim / dim_a)^dims_thin_power), then (x/y, 1, z/y).
  double dims_sigma = 0.08;      // log-std along the largest axis, [0, 2]
  double dims_thin_power = 0.5;  // how much larger the error is along thin axes, [0, 4]

  // --- Yaw confusion of near-symmetric objects (|x - z| / max(x, z) < tolerance):
  //     the displacement set is flipped by 180 degrees about the object's y axis.
  double yaw_flip = 0.1;             // probability of the flip, [0, 1]
  double yaw_flip_tolerance = 0.15;  // relative x/z dims difference below which an object qualifies, [0, 1]
  double yaw_flip_heatmap = 0.5;     // P(the vertex heatmaps flip too | displacement flipped), [0, 1]

  // --- False positives (peaks where there is no target object).
  double fp_rate = 0.3;         // mean number per frame (Poisson), [0, 20]
  double fp_near_object = 0.5;  // fraction placed near a true object (part / duplicate detections), [0, 1]
  double fp_score_min = 0.2;    // peak height, uniform in [fp_score_min, fp_score_max], [0, 1]
  double fp_score_max = 0.7;    // [fp_score_min, 1]

  // --- Background: hm and hm_hp become max(map, heatmap_noise * U(0, 1)) per cell.
  double heatmap_noise = 0.05;  // [0, 1]

  // --- Encoder settings (oracle.h), also settable by name:
  //     reference_truncation (bool), min_overlap, fill_radius (int), num_classes (int).
  OracleOptions oracle;

  // Throws InputError("synthetic network options", "key '<name>'", range).
  void Check() const;
  // Every parameter as "key=value,..." in table order (round-trips through
  // ApplySyntheticOverrides); for provenance in prediction metadata.
  std::string ToOverrideString() const;
  OrderedJson ToJson() const;
};

// Preset names: "oracle", "clean", "typical", "hard".
const std::vector<std::string>& SyntheticPresetNames();
// Throws InputError(source, "preset", ...) for an unknown name.
SyntheticNetworkOptions SyntheticPreset(const std::string& name,
                                        const std::string& source = "synthetic network");
// Applies "key=value,key=value" (whitespace around tokens ignored, empty string
// allowed). Unknown keys, malformed pairs and out-of-range or unparsable values
// throw InputError(source, "key '<name>'", expectation). The result is Check()ed.
void ApplySyntheticOverrides(const std::string& text, SyntheticNetworkOptions* options,
                             const std::string& source = "synthetic overrides");
// Names of every settable key, in table order.
std::vector<std::string> SyntheticParameterNames();

// The error-model parameters alone (the numeric keys of the table, without
// seed and the encoder settings), in table order: what a preset file sets.
std::vector<std::string> SyntheticErrorParameterNames();
// Value of an error-model parameter by name; CPSIM_CHECKs that the name is one.
double GetSyntheticParameter(const SyntheticNetworkOptions& options, const std::string& name);
// Sets one (no range check: Check() the options afterwards).
void SetSyntheticParameter(SyntheticNetworkOptions* options, const std::string& name, double value);
// The range [lo, hi] of an error-model parameter.
std::pair<double, double> SyntheticParameterRange(const std::string& name);

// A preset file (docs/formats.md, "Synthetic-network preset files"): YAML,
//   format: cpsim-synthetic-preset
//   version: 1
//   description: "..."        (optional)
//   base: typical             (optional: a built-in preset for the parameters not listed;
//                              without it every error-model parameter must be listed)
//   parameters: {NAME: value, ...}   (error-model parameters only, each at most once, in range)
//   uncertainty: {NAME: value, ...}  (optional: standard errors, >= 0, of listed parameters)
// Seed and encoder settings are not part of a preset (they come from the head
// source options, as for a built-in preset).
struct SyntheticPresetFile {
  std::string description;
  std::string base;                 // "" or a built-in preset name
  SyntheticNetworkOptions options;  // the preset's error model (seed 0, default encoder)
  std::vector<std::string> listed;  // parameters the file lists, in file order
  std::vector<std::pair<std::string, double>> uncertainty;  // in file order
  // Per-parameter comment written after its value (writer only), e.g. how it was fitted.
  std::vector<std::pair<std::string, std::string>> comments;
};
// Strict reader: any problem is an InputError(file, "LINE:COL (key 'K')", ...).
SyntheticPresetFile ParseSyntheticPresetFile(const std::string& text, const std::string& source);
SyntheticPresetFile ReadSyntheticPresetFile(const std::filesystem::path& file);
// The file text (every error-model parameter listed, no base); reads back to the same options.
std::string SyntheticPresetFileText(const SyntheticPresetFile& preset);
// True iff `text` starts like a preset file (its first non-comment line is
// "format: cpsim-synthetic-preset"): a file that may be replaced by --force.
bool LooksLikeSyntheticPresetFile(const std::string& text);

class SyntheticNetwork {
 public:
  // Check()s the options.
  explicit SyntheticNetwork(SyntheticNetworkOptions options);

  // The perturbed targets of a frame: annotation objects first (in order; a
  // missed object has has_peak false), then false positives.
  std::vector<ObjectTarget> Targets(const FrameAnnotation& frame, const LetterboxTransform& transform) const;
  // Heads: PaintTargets(Targets(...)) plus background noise. Thread-safe.
  Heads Run(const FrameAnnotation& frame, const LetterboxTransform& transform) const;

  const SyntheticNetworkOptions& options() const { return options_; }

 private:
  SyntheticNetworkOptions options_;
};

}  // namespace cpsim
