// Calibration of the synthetic network (pipeline/heads/synthetic_network.h)
// against a real one (docs/calibration.md): the real network's heads of a set
// of frames are compared with the oracle targets of the same frames
// (pipeline/heads/oracle.h), each error term's statistic is measured,
// conditioned as the term is, its parameters are fitted in closed form (MLE /
// least squares / moments), and a simulation-based bias correction makes the
// fit consistent: the synthetic network is run with the fitted parameters on
// the same frames, measured the same way, and each parameter moves by the
// difference between the real and the simulated estimate.
//
// Measurement, per target object (OracleTargets with the heads' transform):
//  - centre found: the highest hm peak (3x3 NMS, value > centre_threshold) not
//    yet taken by another object within centre_radius cells (Chebyshev) of the
//    object's centre cell floor(centre); objects in annotation order;
//  - at a found peak (px, py): score = hm; centre error = (px, py) + reg - centre;
//    log(wh / true wh); displacement error_j = (hps_j - (p_j - floor(centre))) / size
//    (size = max(w, h) of the clipped box), against the identity or the 180-degree
//    yaw-flipped corner assignment (j ^ 5), whichever is nearer (the flip);
//    relative dims: log(scale_x / (x/y)) and log(scale_z / (z/y));
//  - vertex j with a training target (corner inside image and grid): the
//    highest hm_hp[j] peak above vertex_threshold within vertex_radius cells of
//    floor(p_j): found, its height, position error = cell + hp_offset - p_j;
//    corners outside the image but inside the grid: found or not (outside_peak);
//  - per frame: hm peaks above centre_threshold taken by no object are false
//    positives (count, scores, near an object or not); background = the mean of
//    hm (and hm_hp) over cells outside every target box dilated by 3 cells.
// Everything is deterministic and independent of the thread count.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/heads/heads.h"
#include "pipeline/heads/oracle.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {

struct CalibrationOptions {
  double centre_threshold = 0.1;  // hm peak value above which a centre counts as found, (0, 1)
  int centre_radius = 3;          // cells between a found peak and the true centre cell, [0, 16]
  double vertex_threshold = 0.1;  // hm_hp peak value above which a vertex counts as found (decoder's), (0, 1)
  int vertex_radius = 3;          // cells, [0, 16]
  int refine_rounds = 2;          // simulation-based bias-correction rounds, [0, 10]
  int simulation_repeats = 4;     // synthetic passes (seeds) per round, [1, 64]
  std::string base = "typical";   // preset for the parameters that are not measured
  OracleOptions oracle;           // encoder settings of the oracle targets (as the network was trained)
  int threads = 0;                // frames in parallel; results do not depend on it

  void Check() const;  // InputError("calibration options", "key '...'", ...)
};

// What one object, vertex or frame contributed (internal to the fit; public for tests).
struct CentreSample {
  double visible = 1.0, truncation = 0.0, smallness = 0.0, size = 0.0;  // features (size: grid cells)
  bool found = false;
  double score = 0.0;
  Vec2 centre_error = Vec2::Zero();
  bool wh_valid = false;
  Vec2 log_wh_error = Vec2::Zero();
  bool yaw_qualifies = false, yaw_flipped = false;
  std::array<Vec2, kNumVertices> disp_error{};  // normalised by size, nearer assignment
  std::array<bool, kNumVertices> corner_flagged{};
  bool dims_valid = false;
  Vec2 dims_log_error = Vec2::Zero();  // (x/y, z/y)
  Vec3 dims_thin = Vec3::Ones();       // min(4, (max dim / dim_a)^dims_thin_power)
  int heatmap_flip_votes = 0;          // flipped objects: channels nearer j^5 minus channels nearer j
};
struct VertexSample {
  bool occluded = false, self_occluded = false, unsupported = false;
  bool found = false;
  double height = 0.0;
  Vec2 error = Vec2::Zero();
};
struct CalibrationSamples {
  long long frames = 0;
  std::vector<CentreSample> centres;
  std::vector<VertexSample> vertices;
  std::vector<bool> outside;        // corners outside the image, inside the grid: a peak found
  long long vertex_peaks = 0;       // hm_hp peaks above the vertex threshold, all channels
  long long vertex_peaks_free = 0;  // ... farther than vertex_radius from every corner of its channel
  std::vector<int> fp_per_frame;
  std::vector<double> fp_scores;
  long long fp_near = 0;
  double near_area_sum = 0.0;  // sum over false positives of the frame's near-object area fraction
  double bg_hm_sum = 0.0, bg_hm_hp_sum = 0.0;
  long long bg_hm_cells = 0, bg_hm_hp_cells = 0;

  void Append(const CalibrationSamples& o);
};

// Measures one frame (rules above). `model` supplies the fixed shape settings
// the measurement is conditioned on (small_size, yaw_flip_tolerance,
// dims_thin_power). Throws InputError when the heads do not fit the frame.
CalibrationSamples MeasureFrame(const FrameAnnotation& frame, const Heads& heads,
                                const SyntheticNetworkOptions& model, const CalibrationOptions& options);

// One fitted parameter of the error model.
struct FittedParameter {
  std::string name;
  double value = 0.0;        // final (after the bias correction)
  double closed_form = 0.0;  // the closed-form estimate on the real heads
  double se = 0.0;           // standard error (sampling, including the simulation's share)
  long long n = 0;           // samples it rests on
  bool measured = false;     // false: kept at the base preset (no samples, or not measurable)
  std::string method;        // how: "binomial MLE ...", "least squares ...", ...
  std::string note;          // why not measured, bounds hit, ...
};

// A statistic the model fixes (or has no term for), measured on the real heads
// and on the calibrated synthetic network's heads of the same frames.
struct DiagnosticStatistic {
  std::string name;
  std::string what;  // one line
  double real = 0.0, real_se = 0.0;
  double model = 0.0, model_se = 0.0;  // the calibrated synthetic network
  long long n = 0;
  bool defined = false;  // enough samples on both sides
  // |real - model| > 3 combined standard errors: the model does not express it.
  bool Differs() const;
};

struct CalibrationFit {
  SyntheticNetworkOptions options;          // every parameter (measured or the base's)
  std::vector<FittedParameter> parameters;  // error-model parameters, table order
  std::vector<DiagnosticStatistic> diagnostics;
};

// Closed-form fit of `samples` (no simulation); parameters without samples keep `base`.
// vertex_threshold: the one the samples were measured with (CalibrationOptions).
CalibrationFit FitSamples(const CalibrationSamples& samples, const SyntheticNetworkOptions& base,
                          double vertex_threshold = 0.1);
// The diagnostic statistics of `samples` (model side left 0), given the fit.
std::vector<DiagnosticStatistic> MeasureDiagnostics(const CalibrationSamples& samples,
                                                    const CalibrationFit& fit);

struct CalibrationResult {
  CalibrationFit fit;       // final parameters and diagnostics
  CalibrationSamples real;  // what was measured on the real heads
  long long objects = 0;    // target objects measured
  std::vector<std::pair<std::string, double>>
      residual;  // per measured parameter: (real - simulated) / se at the end
};

// The whole calibration: `real` measured on the frames' real heads
// (`transforms`: each frame's heads transform), the closed-form fit, then
// options.refine_rounds rounds of simulation-based correction.
CalibrationResult Calibrate(const CalibrationSamples& real, const std::vector<FrameAnnotation>& frames,
                            const std::vector<LetterboxTransform>& transforms,
                            const CalibrationOptions& options);

// The preset file of a result (every parameter; uncertainty of the measured
// ones; a comment per parameter saying how it was obtained).
SyntheticPresetFile CalibrationPreset(const CalibrationResult& result, const std::string& description);
// The calibration report (Markdown): parameters table, diagnostics table,
// what the model cannot express.
std::string CalibrationReportMarkdown(const CalibrationResult& result, const std::string& title);
OrderedJson CalibrationReportJson(const CalibrationResult& result);

}  // namespace cpsim
