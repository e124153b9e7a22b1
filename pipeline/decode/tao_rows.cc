#include "pipeline/decode/tao_rows.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"

namespace cpsim {

bool StrategyRunsOnDecodedRows(Strategy strategy) { return strategy != Strategy::kSampling; }

void GridToImagePixels(const LetterboxTransform& tr, Detection* d) {
  const GridDetection& g = d->grid;
  auto map = [&](const Vec2& p) { return IsInvalidKeypoint(p) ? p : tr.GridToImage(p); };
  d->ct = tr.GridToImage(g.ct);
  const Vec2 p0 = tr.GridToImage(Vec2(g.bbox.x_min, g.bbox.y_min));
  const Vec2 p1 = tr.GridToImage(Vec2(g.bbox.x_max, g.bbox.y_max));
  d->bbox = Box2{p0.x(), p0.y(), p1.x(), p1.y()};
  for (size_t j = 0; j < kNumVertices; ++j) {
    d->kps[j] = map(g.kps[j]);
    d->kps_displacement_mean[j] = map(g.kps_displacement_mean[j]);
    d->kps_heatmap_mean[j] = map(g.kps_heatmap_mean[j]);
    d->kps_heatmap[j] = map(g.kps_heatmap[j]);
  }
  d->points.resize(g.points.size());
  for (size_t i = 0; i < g.points.size(); ++i) d->points[i] = tr.GridToImage(g.points[i]);
}

namespace {

// The grid quantities of row r's detection (before step 8).
void RowToGridDetection(const TaoDecodedRow& row, size_t r, const DecodeOptions& o, Detection* d) {
  const Vec2 invalid(kInvalidKeypoint, kInvalidKeypoint);
  GridDetection& g = d->grid;
  d->rank = static_cast<int>(r);
  d->class_id = row.class_id;
  d->peak_score = row.score;
  d->score = row.score;
  g.bbox = row.bbox;
  g.ct = Vec2(0.5 * (row.bbox.x_min + row.bbox.x_max), 0.5 * (row.bbox.y_min + row.bbox.y_max));
  d->cell_x = static_cast<int>(std::floor(g.ct.x()));
  d->cell_y = static_cast<int>(std::floor(g.ct.y()));
  d->obj_scale = row.obj_scale;
  g.kps_displacement_mean = row.kps_displacement_mean;
  g.kps_heatmap_mean = row.kps_heatmap_mean;
  if (o.emulate_torch_bool_mask_bug) g.kps_heatmap_mean.fill(invalid);
  g.kps_heatmap = g.kps_heatmap_mean;
  for (size_t j = 0; j < kNumVertices; ++j) {
    d->kps_heatmap_score[j] = IsInvalidKeypoint(g.kps_heatmap[j]) ? -1.0 : 0.0;
  }
  g.points.clear();
  d->point_vertex.clear();
  auto add = [&](const Vec2& p, int j) {
    g.points.push_back(p);
    d->point_vertex.push_back(j);
  };
  for (int j = 0; j < kNumVertices; ++j) {
    const size_t js = static_cast<size_t>(j);
    const bool has_h = !IsInvalidKeypoint(g.kps_heatmap_mean[js]);
    switch (o.strategy) {
      case Strategy::kDisplacement:
        g.kps[js] = g.kps_displacement_mean[js];
        add(g.kps[js], j);
        break;
      case Strategy::kDispHeatmap:
        g.kps[js] = row.kps[js];
        add(g.kps_displacement_mean[js], j);
        if (has_h) add(g.kps_heatmap_mean[js], j);
        break;
      case Strategy::kHeatmap:
        g.kps[js] = g.kps_heatmap_mean[js];
        if (has_h) add(g.kps_heatmap_mean[js], j);
        break;
      case Strategy::kDistance:
        g.kps[js] = row.kps[js];
        add(g.kps[js], j);
        break;
      case Strategy::kSampling:
        break;  // refused by TaoRowsToDetections
    }
  }
}

}  // namespace

size_t TaoRowsToDetections(const Heads& heads, const DecodeOptions& o, double min_score,
                           std::vector<Detection>* out) {
  CPSIM_CHECK(heads.decoded != nullptr && out != nullptr, "decoded heads");
  if (!StrategyRunsOnDecodedRows(o.strategy)) {
    throw InputError("decoded heads", "strategy '" + StrategyName(o.strategy) + "'",
                     "expected displacement, disp_heatmap, heatmap or distance for a model in the decoded "
                     "layout (sampling "
                     "needs the dense vertex heatmaps, which such a model does not output)");
  }
  const std::vector<TaoDecodedRow>& rows = heads.decoded->rows;
  const size_t limit = std::min(rows.size(), static_cast<size_t>(o.top_k));
  size_t n = 0;
  for (size_t r = 0; r < limit; ++r) {
    if (rows[r].score > min_score) ++n;
  }
  if (out->size() < n) out->resize(n);
  size_t k = 0;
  for (size_t r = 0; r < limit; ++r) {
    const TaoDecodedRow& row = rows[r];
    if (!(row.score > min_score)) continue;
    Detection& d = (*out)[k++];
    d = Detection{};
    RowToGridDetection(row, r, o, &d);
    // Step 8: image pixels through the heads' letterbox (heatmap keypoints too).
    GridToImagePixels(heads.transform, &d);
  }
  return n;
}

}  // namespace cpsim
