// CenterPose keypoint decoding (docs/reference.md#decoding; the reference's object_pose_decode and
// post-processing), from Heads to detections with the 2D points PnP uses.
//
// Steps, per head set (grid units until step 8):
//  1. centre peaks: hm cells equal to their 3x3 max (exact, plateaus keep all),
//     top K over all classes; cell (x, y), score = hm value;
//  2. displacement keypoints kps_j = (x + hps[2j], y + hps[2j+1]);
//  3. box: centre (x + reg_x, y + reg_y), corners centre -+ wh / 2;
//  4. vertex peaks: the same NMS on each hm_hp[j], top vertex_top_k per channel,
//     position = cell + hp_offset at the cell, valid iff value > 0.1;
//  5. per detection and vertex the valid peak nearest to kps_j (peaks are shared
//     between detections); none valid: (-10000, -10000) with score -1;
//  6. Distance rule: the heatmap point unless it lies outside the box (strict),
//     its score < 0.1, or its distance to kps_j > 0.3 max(w, h), else kps_j;
//  7. heatmap-mean filter (Disp.+Heatmap, Sampling): the heatmap point is kept
//     iff 0.8 l < x < 1.2 r, 0.8 t < y < 1.2 b (reference: ABSOLUTE grid
//     coordinates times 0.8 / 1.2; MeanBoxRule::kRelative widens the box by
//     relative_box_margin of its size instead), score > 0.1, distance < 0.5
//     max(w, h) and centre score > 0.1; otherwise the sentinel kInvalidKeypoint
//     (-10000, -10000);
//  8. map everything to image pixels with the heads' LetterboxTransform
//     (GridToImage); sentinels stay (-10000, -10000);
//  9. keep score > 0.3, then Gaussian soft-NMS on the image boxes of each
//     class (soft_nms.h); the decayed score is the detection's confidence.
//     Output: class 0's survivors in soft-NMS order, then class 1's, ...
// Grid-level arithmetic is float32 with the reference's operation order, so the
// fixture values are reproduced to float rounding.
// Heads that carry the rows of a model in TAO's decoded layout (Heads::decoded)
// skip steps 1-7: tao_rows.h turns the rows into detections, then step 9 runs.
//
// Strategies (paper Table II; reference rep_mode in brackets) and the points
// they give PnP (each with its vertex index):
//   kDisplacement [3]  the 8 displacement points
//   kHeatmap      [4]  the nearest valid heatmap peak per vertex (no box or
//                      distance test); vertices without one are dropped
//   kDistance     [0]  the 8 points of rule 6
//   kSampling     [2]  per vertex, samples_per_vertex draws (default 20, 160
//                      points) from a 2-component Gaussian mixture around the
//                      rule-7 heatmap point and the displacement point (below)
//   kDispHeatmap  [1]  16 points interleaved [d0, h0, d1, h1, ...], the
//                      rule-7 heatmap points that are invalid dropped (default)
// Detection::kps is the reference's `kps` output for that rep_mode: rule 6 for
// kDistance, kDispHeatmap and kSampling, the displacement points for
// kDisplacement, the nearest peaks (sentinel where none) for kHeatmap.
// kps_heatmap_mean is computed for kDispHeatmap and kSampling only (the
// reference leaves it at the sentinel otherwise).
//
// Sampling (cpsim's seeded version; the reference's is unseeded, uses
// coordinate values as variances and swaps x and y, docs/reference.md, Defects item 4): for vertex j
// with displacement point d and rule-7 heatmap point h, each sample comes with
// probability w = sampling_heatmap_weight (0 when h is invalid) from the
// isotropic Gaussian N(h, s_h^2) and otherwise from N(d, s_d^2), where
//   s_h = the spread of the heatmap peak itself, measured from the curvature of
//         the log-heatmap at the peak cell (PeakSpread, peaks.h), clamped to
//         [sampling_min_sigma, sampling_max_sigma] grid cells;
//   s_d = max(sampling_min_sigma, sampling_displacement_sigma * max(w, h)).
// This is the mixture that fitting 2 components to samples around the two
// estimates converges to, drawn directly. Draws come from
// Rng(SeedFor(sampling_seed, "decode.sampling", {frame_key, rank, j})).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/prediction.h"
#include "pipeline/core/types.h"
#include "pipeline/decode/peaks.h"
#include "pipeline/decode/soft_nms.h"
#include "pipeline/heads/heads.h"

namespace cpsim {

enum class Strategy { kDisplacement, kHeatmap, kDistance, kSampling, kDispHeatmap };
// "displacement", "heatmap", "distance", "sampling", "disp_heatmap".
std::string StrategyName(Strategy s);
// Throws InputError(source, "strategy", ...) for an unknown name.
Strategy ParseStrategy(const std::string& name, const std::string& source = "--strategy");
// CenterPose's rep_mode number of a strategy (0 Distance, 1 Disp.+Heatmap,
// 2 Sampling, 3 Displacement, 4 Heatmap).
int RepMode(Strategy s);

// Rule 7's box test.
enum class MeanBoxRule {
  kReferenceAbsolute,  // 0.8 l < x < 1.2 r, 0.8 t < y < 1.2 b (absolute coordinates, as CenterPose)
  kRelative,           // l - m w < x < r + m w, t - m h < y < b + m h, m = relative_box_margin
};

struct DecodeOptions {
  Strategy strategy = Strategy::kDispHeatmap;  // points given to PnP (table above)
  int top_k = 100;                             // centre peaks kept (K), [1, 10000]
  int vertex_top_k = 100;                      // vertex peaks kept per channel, [1, 10000]
  double vertex_threshold = 0.1;        // a vertex peak is valid iff its value > this (rules 4, 6, 7), [0, 1]
  double keep_threshold = 0.3;          // detections kept iff score > this before soft-NMS, [0, 1]
  double distance_fraction = 0.3;       // rule 6: heatmap point rejected beyond this times max(w, h), > 0
  double mean_distance_fraction = 0.5;  // rule 7: kept only within this times max(w, h), > 0
  double mean_center_threshold = 0.1;   // rule 7: kept only if the centre score > this, [0, 1]
  MeanBoxRule mean_box_rule = MeanBoxRule::kReferenceAbsolute;  // rule 7's box test
  double mean_box_low = 0.8;                                    // kReferenceAbsolute: lower factor, > 0
  double mean_box_high = 1.2;                                   // kReferenceAbsolute: upper factor, > 0
  double relative_box_margin = 0.2;  // kRelative: margin as a fraction of box width/height, [0, 10]
  // docs/reference.md, Defects item 1: on PyTorch >= 1.2 the reference's 7-mask sum is a logical or and
  // "== 7" never holds, so every rule-7 point is rejected and Disp.+Heatmap
  // silently becomes Displacement. true reproduces that defect; false (default)
  // does the intended thing (the PyTorch 1.1 semantics the fixtures use).
  bool emulate_torch_bool_mask_bug = false;
  bool soft_nms = true;             // step 9's soft-NMS (false: keep-threshold only)
  double soft_nms_sigma = 0.5;      // Gaussian decay exp(-IoU^2 / sigma), > 0
  double soft_nms_threshold = 0.3;  // boxes whose decayed score falls below this are dropped, [0, 1]
  // Sampling strategy (see above).
  std::uint64_t sampling_seed = 0;            // seed of the sample draws
  int samples_per_vertex = 20;                // [1, 1000]
  double sampling_heatmap_weight = 0.5;       // mixture weight of the heatmap component, [0, 1]
  double sampling_displacement_sigma = 0.03;  // s_d as a fraction of max(w, h), >= 0
  double sampling_min_sigma = 0.25;           // grid cells, > 0
  double sampling_max_sigma = 4.0;            // grid cells, >= sampling_min_sigma

  // Throws InputError("decode options", "key '<field>'", ...).
  void Check() const;
  OrderedJson ToJson() const;
};

// Grid-unit values of one detection, as the reference's object_pose_decode
// returns them (before mapping back).
struct GridDetection {
  Vec2 ct = Vec2::Zero();
  Box2 bbox;
  std::array<Vec2, kNumVertices> kps = ZeroArray<Vec2, kNumVertices>();
  std::array<Vec2, kNumVertices> kps_displacement_mean = ZeroArray<Vec2, kNumVertices>();
  std::array<Vec2, kNumVertices> kps_heatmap_mean = ZeroArray<Vec2, kNumVertices>();
  std::array<Vec2, kNumVertices> kps_heatmap = ZeroArray<Vec2, kNumVertices>();
  std::vector<Vec2> points;  // the strategy's PnP points, grid units
};

// One detection: the reference's fields in image pixels (camera.h convention),
// plus the grid-unit values.
struct Detection {
  int rank = 0;      // position in the centre top-K list (0 = highest peak)
  int class_id = 0;  // hm channel
  int cell_x = 0;    // centre peak cell (grid)
  int cell_y = 0;
  double peak_score = 0.0;  // hm value at the peak
  double score = 0.0;       // confidence: peak_score decayed by soft-NMS
  Vec2 ct = Vec2::Zero();   // box centre
  Box2 bbox;                // 2D box (x1, y1, x2, y2)
  std::array<Vec2, kNumVertices> kps = ZeroArray<Vec2, kNumVertices>();  // rep_mode's 8-point selection
  std::array<Vec2, kNumVertices> kps_displacement_mean = ZeroArray<Vec2, kNumVertices>();
  std::array<Vec2, kNumVertices> kps_heatmap_mean =
      ZeroArray<Vec2, kNumVertices>();  // rule 7 (sentinel = invalid)
  std::array<Vec2, kNumVertices> kps_heatmap =
      ZeroArray<Vec2, kNumVertices>();                   // nearest peak (sentinel = none)
  std::array<double, kNumVertices> kps_heatmap_score{};  // the nearest peak's value, -1 if none valid
  Vec3 obj_scale = Vec3::Ones();                         // relative dims (x/y, 1, z/y) at the peak
  std::vector<Vec2> points;                              // PnP points, image pixels
  std::vector<int> point_vertex;                         // vertex index (0..7) of each point
  GridDetection grid;
};

// True iff p is CenterPose's invalid-keypoint sentinel (-10000, -10000).
inline bool IsInvalidKeypoint(const Vec2& p) {
  return p.x() == kInvalidKeypoint && p.y() == kInvalidKeypoint;
}

struct DecodeResult {
  std::vector<Detection> detections;  // after soft-NMS, in its output order
  int num_candidates = 0;             // centre peaks above keep_threshold (before soft-NMS)
  int num_suppressed = 0;             // removed by soft-NMS
};

// Decoder with reusable work buffers: construct once, call per frame. Not
// thread-safe (one Decoder per thread); results do not depend on which
// Decoder ran them.
class Decoder {
 public:
  // Check()s the options.
  explicit Decoder(DecodeOptions options);

  // Steps 1-9. `frame_key` seeds the Sampling strategy (e.g. the frame index).
  // Validates the head shapes against the transform and every value it reads
  // (peak heights in [0, 1], finite regressions at peaks): InputError on bad
  // heads. (A full Heads::Check costs more than decoding; the head sources run it.)
  void Decode(const Heads& heads, DecodeResult* out, std::uint64_t frame_key = 0);
  DecodeResult Decode(const Heads& heads, std::uint64_t frame_key = 0);

  // Steps 1-8 for the centre peaks with score > min_score, in top-K order, no
  // keep threshold and no soft-NMS (for fixture comparisons: grid values in
  // Detection::grid).
  std::vector<Detection> DecodeCandidates(const Heads& heads, double min_score, std::uint64_t frame_key = 0);

  const DecodeOptions& options() const { return options_; }

 private:
  // Fills (*out)[0..n) for the centre peaks above min_score; returns n.
  size_t Candidates(const Heads& heads, double min_score, std::uint64_t frame_key,
                    std::vector<Detection>* out);
  void DecodeOne(const Heads& heads, const Peak& peak, int rank, std::uint64_t frame_key, Detection* d);
  // The centre's box (grid units) and the distance limits of steps 6 and 7.
  struct CellBox {
    float l = 0.0f, t = 0.0f, r = 0.0f, b = 0.0f;
    float dist6 = 0.0f, dist7 = 0.0f;
  };
  // Steps 5-7 for vertex j (displacement point (kx, ky)): fills its grid keypoints;
  // returns the index of its nearest vertex peak (-1: none).
  int DecodeVertex(int j, float kx, float ky, const CellBox& box, float center_score, Detection* d) const;
  // The strategy's PnP points (grid units) and their vertex indices.
  void CollectPoints(const Heads& heads, int rank, std::uint64_t frame_key, float maxside,
                     const std::array<int, kNumVertices>& nearest_idx, Detection* d) const;

  // A valid vertex peak: position = cell + hp_offset (float, as the reference).
  struct VertexPeak {
    float x;
    float y;
    float score;
    int cell_x;
    int cell_y;
  };

  DecodeOptions options_;
  std::vector<Peak> centre_peaks_;
  std::vector<Peak> peak_buffer_;
  std::vector<float> nms_scratch_;
  std::array<std::vector<VertexPeak>, kNumVertices> vertex_peaks_;
  std::vector<Detection> scratch_;
  std::vector<Box2> nms_boxes_;
  std::vector<double> nms_scores_;
  std::vector<size_t> nms_index_;
  SoftNmsResult nms_;
};

// One-shot convenience: Decoder(options).Decode(heads, frame_key).
DecodeResult Decode(const Heads& heads, const DecodeOptions& options = {}, std::uint64_t frame_key = 0);

// Copies the detector fields (score, ct, bbox, kps_displacement_mean,
// kps_heatmap_mean, obj_scale) into a PredictedObject (pose fields untouched).
void FillPredictedObject(const Detection& d, PredictedObject* p);

}  // namespace cpsim
