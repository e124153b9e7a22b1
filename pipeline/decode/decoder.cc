#include "pipeline/decode/decoder.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "pipeline/core/error.h"
#include "pipeline/core/random.h"
#include "pipeline/core/text.h"
#include "pipeline/decode/tao_rows.h"

namespace cpsim {

std::string StrategyName(Strategy s) {
  switch (s) {
    case Strategy::kDisplacement:
      return "displacement";
    case Strategy::kHeatmap:
      return "heatmap";
    case Strategy::kDistance:
      return "distance";
    case Strategy::kSampling:
      return "sampling";
    case Strategy::kDispHeatmap:
      return "disp_heatmap";
  }
  return "disp_heatmap";
}

Strategy ParseStrategy(const std::string& name, const std::string& source) {
  for (Strategy s : {Strategy::kDisplacement, Strategy::kHeatmap, Strategy::kDistance, Strategy::kSampling,
                     Strategy::kDispHeatmap}) {
    if (name == StrategyName(s)) return s;
  }
  throw InputError(
      source, "strategy",
      "expected one of displacement, heatmap, distance, sampling, disp_heatmap, got '" + name + "'");
}

int RepMode(Strategy s) {
  switch (s) {
    case Strategy::kDistance:
      return 0;
    case Strategy::kDispHeatmap:
      return 1;
    case Strategy::kSampling:
      return 2;
    case Strategy::kDisplacement:
      return 3;
    case Strategy::kHeatmap:
      return 4;
  }
  return 1;
}

namespace {

void Range(double v, double lo, double hi, const char* key) {
  if (!(std::isfinite(v) && v >= lo && v <= hi)) {
    throw InputError(
        "decode options", std::string("key '") + key + "'",
        "expected a value in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "], got " + FormatNumber(v));
  }
}
void Positive(double v, const char* key) {
  if (!(std::isfinite(v) && v > 0.0)) {
    throw InputError("decode options", std::string("key '") + key + "'",
                     "expected a positive value, got " + FormatNumber(v));
  }
}

}  // namespace

void DecodeOptions::Check() const {
  Range(top_k, 1, 10000, "top_k");
  Range(vertex_top_k, 1, 10000, "vertex_top_k");
  Range(vertex_threshold, 0, 1, "vertex_threshold");
  Range(keep_threshold, 0, 1, "keep_threshold");
  Positive(distance_fraction, "distance_fraction");
  Positive(mean_distance_fraction, "mean_distance_fraction");
  Range(mean_center_threshold, 0, 1, "mean_center_threshold");
  Positive(mean_box_low, "mean_box_low");
  Positive(mean_box_high, "mean_box_high");
  Range(relative_box_margin, 0, 10, "relative_box_margin");
  Positive(soft_nms_sigma, "soft_nms_sigma");
  Range(soft_nms_threshold, 0, 1, "soft_nms_threshold");
  Range(samples_per_vertex, 1, 1000, "samples_per_vertex");
  Range(sampling_heatmap_weight, 0, 1, "sampling_heatmap_weight");
  Range(sampling_displacement_sigma, 0, 100, "sampling_displacement_sigma");
  Positive(sampling_min_sigma, "sampling_min_sigma");
  Range(sampling_max_sigma, sampling_min_sigma, 1e6, "sampling_max_sigma");
}

OrderedJson DecodeOptions::ToJson() const {
  OrderedJson j;
  j["strategy"] = StrategyName(strategy);
  j["top_k"] = top_k;
  j["vertex_top_k"] = vertex_top_k;
  j["vertex_threshold"] = vertex_threshold;
  j["keep_threshold"] = keep_threshold;
  j["distance_fraction"] = distance_fraction;
  j["mean_distance_fraction"] = mean_distance_fraction;
  j["mean_center_threshold"] = mean_center_threshold;
  j["mean_box_rule"] = mean_box_rule == MeanBoxRule::kReferenceAbsolute ? "reference_absolute" : "relative";
  j["mean_box_low"] = mean_box_low;
  j["mean_box_high"] = mean_box_high;
  j["relative_box_margin"] = relative_box_margin;
  j["emulate_torch_bool_mask_bug"] = emulate_torch_bool_mask_bug;
  j["soft_nms"] = soft_nms;
  j["soft_nms_sigma"] = soft_nms_sigma;
  j["soft_nms_threshold"] = soft_nms_threshold;
  j["sampling_seed"] = sampling_seed;
  j["samples_per_vertex"] = samples_per_vertex;
  j["sampling_heatmap_weight"] = sampling_heatmap_weight;
  j["sampling_displacement_sigma"] = sampling_displacement_sigma;
  j["sampling_min_sigma"] = sampling_min_sigma;
  j["sampling_max_sigma"] = sampling_max_sigma;
  return j;
}

Decoder::Decoder(DecodeOptions options) : options_(std::move(options)) { options_.Check(); }

namespace {

// Shapes only: the head sources validate values (Heads::Check); the decoder
// re-checks every value it reads.
void CheckShapes(const Heads& h) {
  const int gh = h.transform.grid_height(), gw = h.transform.grid_width();
  for (int i = 0; i < kNumHeads; ++i) {
    const Tensor3f& t = h.Get(i);
    const int want = kHeadChannels[static_cast<size_t>(i)];
    const bool ok = !t.empty() && (want == 0 || t.channels() == want) && t.height() == gh && t.width() == gw;
    if (!ok) {
      throw InputError("heads", std::string("head '") + kHeadNames[static_cast<size_t>(i)] + "'",
                       "expected shape (" + (want ? std::to_string(want) : std::string("C")) + ", " +
                           std::to_string(gh) + ", " + std::to_string(gw) + ") for " +
                           h.transform.ToString() + ", got " + t.ShapeString());
    }
  }
}

float Read(const Tensor3f& t, int c, int y, int x, int head) {
  const float v = t.at(c, y, x);
  if (!std::isfinite(v)) {
    throw InputError("heads",
                     std::string("head '") + kHeadNames[static_cast<size_t>(head)] + "' at (c=" +
                         std::to_string(c) + ", y=" + std::to_string(y) + ", x=" + std::to_string(x) + ")",
                     "expected a finite value");
  }
  return v;
}

void CheckPeak(const Peak& p, int head) {
  if (!(p.score >= 0.0f && p.score <= 1.0f)) {
    throw InputError("heads",
                     std::string("head '") + kHeadNames[static_cast<size_t>(head)] +
                         "' at (c=" + std::to_string(p.channel) + ", y=" + std::to_string(p.y) +
                         ", x=" + std::to_string(p.x) + ")",
                     "expected a heatmap value in [0, 1], got " + std::to_string(p.score));
  }
}

constexpr float kSentinel = static_cast<float>(kInvalidKeypoint);

Vec2 V(float x, float y) { return {static_cast<double>(x), static_cast<double>(y)}; }

}  // namespace

void Decoder::DecodeOne(const Heads& h, const Peak& peak, int rank, std::uint64_t frame_key, Detection* d) {
  const DecodeOptions& o = options_;
  const int x = peak.x, y = peak.y;
  const auto xs = static_cast<float>(x), ys = static_cast<float>(y);
  d->rank = rank;
  d->class_id = peak.channel;
  d->cell_x = x;
  d->cell_y = y;
  d->peak_score = static_cast<double>(peak.score);
  d->score = d->peak_score;

  // Steps 2, 3.
  std::array<float, 2 * kNumVertices> kd;
  for (int k = 0; k < 2 * kNumVertices; ++k)
    kd[static_cast<size_t>(k)] = (k % 2 == 0 ? xs : ys) + Read(h.hps, k, y, x, 2);
  const float cx = xs + Read(h.reg, 0, y, x, 3), cy = ys + Read(h.reg, 1, y, x, 3);
  const float w = Read(h.wh, 0, y, x, 1), hh = Read(h.wh, 1, y, x, 1);
  CellBox box;
  box.l = cx - w / 2.0f;
  box.t = cy - hh / 2.0f;
  box.r = cx + w / 2.0f;
  box.b = cy + hh / 2.0f;
  for (int k = 0; k < 3; ++k) d->obj_scale[k] = static_cast<double>(Read(h.scale, k, y, x, 6));
  const float maxside = std::max(box.b - box.t, box.r - box.l);
  box.dist6 = maxside * static_cast<float>(o.distance_fraction);
  box.dist7 = maxside * static_cast<float>(o.mean_distance_fraction);

  GridDetection& g = d->grid;
  g.ct = V(cx, cy);
  g.bbox = Box2{box.l, box.t, box.r, box.b};
  std::array<int, kNumVertices> nearest_idx{};
  for (int j = 0; j < kNumVertices; ++j) {
    const size_t js = static_cast<size_t>(j);
    nearest_idx[js] = DecodeVertex(j, kd[2 * js], kd[2 * js + 1], box, peak.score, d);
  }
  CollectPoints(h, rank, frame_key, maxside, nearest_idx, d);
  GridToImagePixels(h.transform, d);
}

int Decoder::DecodeVertex(int j, float kx, float ky, const CellBox& box, float center_score,
                          Detection* d) const {
  const DecodeOptions& o = options_;
  const size_t js = static_cast<size_t>(j);
  const float thr = static_cast<float>(o.vertex_threshold);
  const float l = box.l, t = box.t, r = box.r, b = box.b;
  const bool want_mean = o.strategy == Strategy::kDispHeatmap || o.strategy == Strategy::kSampling;
  GridDetection& g = d->grid;
  // Step 5: nearest valid peak (first in top-K order on ties).
  float hx = kSentinel, hy = kSentinel, hs = -1.0f;
  float best = 0.0f;
  int best_i = -1;
  const auto& peaks = vertex_peaks_[js];
  for (size_t i = 0; i < peaks.size(); ++i) {
    const float dx = kx - peaks[i].x, dy = ky - peaks[i].y;
    const float dist = std::sqrt(dx * dx + dy * dy);
    if (best_i < 0 || dist < best) {
      best = dist;
      best_i = static_cast<int>(i);
    }
  }
  if (best_i >= 0) {
    const VertexPeak& p = peaks[static_cast<size_t>(best_i)];
    hx = p.x;
    hy = p.y;
    hs = p.score;
  } else {
    const float dx = kx - kSentinel, dy = ky - kSentinel;
    best = std::sqrt(dx * dx + dy * dy);
  }
  g.kps_displacement_mean[js] = V(kx, ky);
  g.kps_heatmap[js] = V(hx, hy);
  d->kps_heatmap_score[js] = static_cast<double>(hs);
  // Step 6.
  const bool reject6 = hx < l || hx > r || hy < t || hy > b || hs < thr || best > box.dist6;
  const Vec2 p6 = reject6 ? V(kx, ky) : V(hx, hy);
  // Step 7.
  Vec2 p7(kInvalidKeypoint, kInvalidKeypoint);
  if (want_mean && !o.emulate_torch_bool_mask_bug) {
    bool in_box;
    if (o.mean_box_rule == MeanBoxRule::kReferenceAbsolute) {
      const float lo = static_cast<float>(o.mean_box_low), hi = static_cast<float>(o.mean_box_high);
      in_box = hx > lo * l && hx < hi * r && hy > lo * t && hy < hi * b;
    } else {
      const float m = static_cast<float>(o.relative_box_margin);
      in_box = hx > l - m * (r - l) && hx < r + m * (r - l) && hy > t - m * (b - t) && hy < b + m * (b - t);
    }
    const bool keep7 =
        in_box && hs > thr && best < box.dist7 && center_score > static_cast<float>(o.mean_center_threshold);
    if (keep7) p7 = V(hx, hy);
  }
  g.kps_heatmap_mean[js] = p7;
  switch (o.strategy) {
    case Strategy::kDisplacement:
      g.kps[js] = V(kx, ky);
      break;
    case Strategy::kHeatmap:
      g.kps[js] = V(hx, hy);
      break;
    default:
      g.kps[js] = p6;
      break;
  }
  return best_i;
}

void Decoder::CollectPoints(const Heads& h, int rank, std::uint64_t frame_key, float maxside,
                            const std::array<int, kNumVertices>& nearest_idx, Detection* d) const {
  const DecodeOptions& o = options_;
  GridDetection& g = d->grid;
  // PnP points (grid units) and vertex indices.
  g.points.clear();
  d->point_vertex.clear();
  auto add = [&](const Vec2& p, int j) {
    g.points.push_back(p);
    d->point_vertex.push_back(j);
  };
  switch (o.strategy) {
    case Strategy::kDisplacement:
      for (int j = 0; j < kNumVertices; ++j) add(g.kps_displacement_mean[static_cast<size_t>(j)], j);
      break;
    case Strategy::kHeatmap:
      for (int j = 0; j < kNumVertices; ++j) {
        if (!IsInvalidKeypoint(g.kps_heatmap[static_cast<size_t>(j)]))
          add(g.kps_heatmap[static_cast<size_t>(j)], j);
      }
      break;
    case Strategy::kDistance:
      for (int j = 0; j < kNumVertices; ++j) add(g.kps[static_cast<size_t>(j)], j);
      break;
    case Strategy::kDispHeatmap:
      for (int j = 0; j < kNumVertices; ++j) {
        add(g.kps_displacement_mean[static_cast<size_t>(j)], j);
        if (!IsInvalidKeypoint(g.kps_heatmap_mean[static_cast<size_t>(j)]))
          add(g.kps_heatmap_mean[static_cast<size_t>(j)], j);
      }
      break;
    case Strategy::kSampling: {
      const double sd =
          std::max(o.sampling_min_sigma, o.sampling_displacement_sigma * static_cast<double>(maxside));
      for (int j = 0; j < kNumVertices; ++j) {
        const size_t js = static_cast<size_t>(j);
        const bool has_h = !IsInvalidKeypoint(g.kps_heatmap_mean[js]);
        double sh = o.sampling_min_sigma;
        if (has_h) {
          const VertexPeak& p = vertex_peaks_[js][static_cast<size_t>(nearest_idx[js])];
          sh = std::clamp(PeakSpread(h.hm_hp, j, p.cell_x, p.cell_y), o.sampling_min_sigma,
                          o.sampling_max_sigma);
        }
        const double wh = has_h ? o.sampling_heatmap_weight : 0.0;
        Rng rng(SeedFor(o.sampling_seed, "decode.sampling",
                        {frame_key, static_cast<std::uint64_t>(rank), static_cast<std::uint64_t>(j)}));
        for (int s = 0; s < o.samples_per_vertex; ++s) {
          const double u = rng.Uniform();
          const double n1 = rng.Normal(), n2 = rng.Normal();
          const bool from_h = u < wh;
          const Vec2& c = from_h ? g.kps_heatmap_mean[js] : g.kps_displacement_mean[js];
          const double sg = from_h ? sh : sd;
          add(c + sg * Vec2(n1, n2), j);
        }
      }
      break;
    }
  }
}

size_t Decoder::Candidates(const Heads& h, double min_score, std::uint64_t frame_key,
                           std::vector<Detection>* out) {
  // Rows of a model in TAO's decoded layout: steps 1-8 were (mostly) done in its graph.
  if (h.decoded) return TaoRowsToDetections(h, options_, min_score, out);
  CheckShapes(h);
  const DecodeOptions& o = options_;
  // Step 1: centre peaks above min_score (float threshold strictly below the
  // double one, then the exact double test).
  FindPeaks(h.hm, 0, h.hm.channels() - 1, std::nextafter(static_cast<float>(min_score), -1.0f), o.top_k,
            &centre_peaks_, &nms_scratch_);
  size_t n = 0;
  for (const Peak& p : centre_peaks_) {
    CheckPeak(p, 0);
    if (static_cast<double>(p.score) > min_score) ++n;
  }
  if (n == 0) return 0;
  // Step 4: vertex peaks, valid ones only.
  const float thr = static_cast<float>(o.vertex_threshold);
  for (int j = 0; j < kNumVertices; ++j) {
    FindPeaks(h.hm_hp, j, j, thr, o.vertex_top_k, &peak_buffer_, &nms_scratch_);
    auto& vp = vertex_peaks_[static_cast<size_t>(j)];
    vp.clear();
    for (const Peak& p : peak_buffer_) {
      CheckPeak(p, 4);
      vp.push_back(VertexPeak{static_cast<float>(p.x) + Read(h.hp_offset, 0, p.y, p.x, 5),
                              static_cast<float>(p.y) + Read(h.hp_offset, 1, p.y, p.x, 5), p.score, p.x,
                              p.y});
    }
  }
  if (out->size() < n) out->resize(n);
  size_t k = 0;
  for (size_t rank = 0; rank < centre_peaks_.size(); ++rank) {
    const Peak& p = centre_peaks_[rank];
    if (!(static_cast<double>(p.score) > min_score)) continue;
    DecodeOne(h, p, static_cast<int>(rank), frame_key, &(*out)[k++]);
  }
  return n;
}

std::vector<Detection> Decoder::DecodeCandidates(const Heads& heads, double min_score,
                                                 std::uint64_t frame_key) {
  std::vector<Detection> out;
  const size_t n = Candidates(heads, min_score, frame_key, &out);
  out.resize(n);
  return out;
}

void Decoder::Decode(const Heads& heads, DecodeResult* out, std::uint64_t frame_key) {
  CPSIM_CHECK(out != nullptr, "Decode output");
  const DecodeOptions& o = options_;
  const size_t n = Candidates(heads, o.keep_threshold, frame_key, &scratch_);
  out->num_candidates = static_cast<int>(n);
  out->num_suppressed = 0;
  if (!o.soft_nms) {
    if (out->detections.size() < n) out->detections.resize(n);
    for (size_t i = 0; i < n; ++i) std::swap(out->detections[i], scratch_[i]);
    out->detections.resize(n);
    return;
  }
  // Soft-NMS per class (CenterNet's results[class]), classes in increasing order.
  size_t m = 0;
  const int classes = heads.decoded ? heads.decoded->num_classes() : heads.num_classes();
  for (int cls = 0; cls < classes; ++cls) {
    nms_boxes_.clear();
    nms_scores_.clear();
    nms_index_.clear();
    for (size_t i = 0; i < n; ++i) {
      if (scratch_[i].class_id != cls) continue;
      nms_boxes_.push_back(scratch_[i].bbox);
      nms_scores_.push_back(scratch_[i].score);
      nms_index_.push_back(i);
    }
    if (nms_boxes_.empty()) continue;
    SoftNmsGaussian(nms_boxes_, nms_scores_, o.soft_nms_sigma, o.soft_nms_threshold, &nms_);
    if (out->detections.size() < m + nms_.kept.size()) out->detections.resize(m + nms_.kept.size());
    for (size_t i = 0; i < nms_.kept.size(); ++i, ++m) {
      std::swap(out->detections[m], scratch_[nms_index_[static_cast<size_t>(nms_.kept[i])]]);
      out->detections[m].score = nms_.scores[i];
    }
  }
  out->detections.resize(m);
  out->num_suppressed = static_cast<int>(n - m);
}

DecodeResult Decoder::Decode(const Heads& heads, std::uint64_t frame_key) {
  DecodeResult r;
  Decode(heads, &r, frame_key);
  return r;
}

DecodeResult Decode(const Heads& heads, const DecodeOptions& options, std::uint64_t frame_key) {
  Decoder d(options);
  return d.Decode(heads, frame_key);
}

void FillPredictedObject(const Detection& d, PredictedObject* p) {
  CPSIM_CHECK(p != nullptr, "FillPredictedObject output");
  p->score = d.score;
  p->ct = d.ct;
  p->bbox = d.bbox;
  p->kps_displacement_mean = d.kps_displacement_mean;
  p->kps_heatmap_mean = d.kps_heatmap_mean;
  p->obj_scale = d.obj_scale;
}

}  // namespace cpsim
