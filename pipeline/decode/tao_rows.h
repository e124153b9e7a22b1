// Detections from the rows of a model in TAO's decoded layout (Heads::decoded,
// pipeline/heads/tao_decoded.h): what Decoder::Decode runs instead of steps 1-7
// when the heads carry rows. The decoder inside such a model already found the
// centre peaks, the displacement keypoints and the gated heatmap keypoints, so
// cpsim only chooses the points per strategy, maps them to image pixels with
// the heads' LetterboxTransform (step 8, heatmap keypoints included) and keeps
// its step 9 (keep threshold, Gaussian soft-NMS per class). Per strategy:
//   kDisplacement  kps_displacement_mean (the 8 points)
//   kDispHeatmap   [d0, h0, d1, h1, ...] with h = kps_heatmap_mean, invalid ones dropped
//   kHeatmap       kps_heatmap_mean where valid (the model outputs no ungated nearest peak)
//   kDistance      the model's kps (its heatmap point where valid and near the box,
//                  else the displacement point: the Distance rule)
//   kSampling      refused (InputError): it needs the dense vertex heatmaps
// Detection::kps is the model's kps for kDistance and kDispHeatmap, the
// displacement points for kDisplacement, kps_heatmap_mean for kHeatmap;
// kps_heatmap = kps_heatmap_mean; ct = the box centre; cell = ct rounded down;
// rank = the row. Of the decode options only strategy, top_k (the first top_k
// rows), keep_threshold, the soft-NMS settings and emulate_torch_bool_mask_bug
// (every heatmap keypoint invalid) apply: the model's own decoder used its own
// thresholds and box rules.
#pragma once

#include <vector>

#include "pipeline/decode/decoder.h"

namespace cpsim {

// Fills (*out)[0..n) with the detections of the rows whose score > min_score,
// in row order; returns n. Requires heads.decoded.
size_t TaoRowsToDetections(const Heads& heads, const DecodeOptions& options, double min_score,
                           std::vector<Detection>* out);

// True iff `strategy` can run on decoded rows (all but kSampling).
bool StrategyRunsOnDecodedRows(Strategy strategy);

// Step 8, shared with Decoder: the detection's grid quantities (d->grid: centre,
// box, keypoints, PnP points) into image pixels through the heads' letterbox
// (invalid keypoint sentinels unchanged).
void GridToImagePixels(const LetterboxTransform& transform, Detection* d);

}  // namespace cpsim
