#include "pipeline/eval/evaluator.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <tuple>

#include "pipeline/core/error.h"
#include "pipeline/eval/ap.h"
#include "pipeline/eval/iou3d.h"
#include "pipeline/eval/matching.h"
#include "pipeline/eval/metrics.h"

namespace cpsim {

std::optional<double> CategoryReport::ApAt(Metric m, int bin) const {
  if (!metrics[m].ap || bin < 0 || bin >= kNumThresholds) return std::nullopt;
  return (*metrics[m].ap)[bin];
}

namespace {

template <size_t N, typename V>
bool AllFiniteArray(const std::array<V, N>& a) {
  for (const auto& v : a) {
    if (!v.allFinite()) return false;
  }
  return true;
}

std::string Key(size_t i, const char* field) { return "objects[" + std::to_string(i) + "]." + field; }

void ValidateGt(const ObjectAnnotation& o, size_t i, const std::string& source) {
  if (!AllFiniteArray(o.keypoints_3d))
    throw InputError(source, Key(i, "keypoints_3d"), "9 finite 3D keypoints");
  if (!AllFiniteArray(o.keypoints_2d))
    throw InputError(source, Key(i, "keypoints_2d"), "9 finite 2D keypoints");
  if (!(o.dims.allFinite() && o.dims.minCoeff() > 0.0)) {
    throw InputError(source, Key(i, "dims"), "positive finite dims (x, y, z) in metres");
  }
  if (!(o.visible_fraction >= 0.0 && o.visible_fraction <= 1.0)) {
    throw InputError(source, Key(i, "visible_fraction"), "a number in [0, 1]");
  }
}

// A pose-ok prediction is usable iff every number the metrics read is finite.
bool PredictionUsable(const PredictedObject& p) {
  return p.cam_from_object.IsFinite() && AllFiniteArray(p.kps_3d_cam) && AllFiniteArray(p.kps_pnp) &&
         p.dims.allFinite() && p.dims.minCoeff() > 0.0;
}

// The detector's 2D keypoints (centre + displacement corners), for matching a
// prediction whose pose failed; false if unusable.
bool DetectorKeypoints(const PredictedObject& p, Keypoints2* out) {
  (*out)[0] = p.ct;
  for (int j = 0; j < kNumVertices; ++j) {
    const Vec2& v = p.kps_displacement_mean[j];
    if (!v.allFinite() || v.x() == kInvalidKeypoint || v.y() == kInvalidKeypoint) return false;
    (*out)[j + 1] = v;
  }
  return out->at(0).allFinite();
}

OrderedJson KeypointsOrNull(const Keypoints3* k) { return k ? ToJson(*k) : OrderedJson(nullptr); }

struct Measurement {
  std::array<double, kNumMetrics> values{};
  unsigned measured = 0;
  int symmetry_rotations = 1;
  double best_rotation_rad = 0.0;
  Keypoints3 pred_keypoints = ZeroKeypoints3();  // as compared (rotated if symmetric)
};

Measurement Measure(const PredictedObject& p, const Keypoints2& pred_norm, const ObjectAnnotation& g,
                    const Keypoints2& gt_norm, const Box3& gt_box, const Intrinsics& intrinsics,
                    const EvalOptions& o) {
  Measurement m;
  for (int k = 0; k < kNumMetrics; ++k) m.values[k] = o.WorstValue(static_cast<Metric>(k));
  auto set = [&](Metric k, double v) {
    if (std::isfinite(v)) {
      m.values[k] = v;
      m.measured |= 1u << k;
    }
  };
  const int rotations = SymmetryRotations(g, o.symmetry);
  m.symmetry_rotations = rotations;
  const bool metric_ok = p.scale_ok || !o.require_metric_scale;
  const Box3 pred_box = FitBox(p.kps_3d_cam);
  Box3 best_box = pred_box;
  double iou = 0.0;
  if (rotations > 1) {
    Box3 sweep = pred_box;
    if (!metric_ok && pred_box.dims.y() > 0.0) {
      // Rescale about the camera centre to the GT height: projections and angles
      // are unchanged, the IoU is comparable for choosing the rotation only.
      const double s = g.dims.y() / pred_box.dims.y();
      sweep.dims *= s;
      sweep.target_from_box.translation *= s;
    }
    const SymmetricIouResult sym = SymmetricIou3d(sweep, gt_box, rotations, o.iou);
    iou = sym.best.iou;
    m.best_rotation_rad = sym.best_angle_rad;
    best_box = RotateBoxAboutUp(pred_box, sym.best_angle_rad);
    m.pred_keypoints = best_box.Keypoints();
  } else {
    iou = Iou3d(pred_box, gt_box, o.iou).iou;
    m.pred_keypoints = p.kps_3d_cam;
  }
  if (metric_ok) set(kMetricIou, iou);
  const ViewpointError vp = ComputeViewpointError(best_box.target_from_box, gt_box.target_from_box);
  set(kMetricAzimuth, vp.azimuth_deg);
  set(kMetricElevation, vp.elevation_deg);
  if (rotations > 1) {
    set(kMetricError2d,
        MinError2dOverGtRotations(pred_norm, gt_norm, g.keypoints_3d, intrinsics, rotations).error);
  } else {
    set(kMetricError2d, Error2d(pred_norm, gt_norm));
  }
  set(kMetricRelDims, RelativeDimsError(p.dims, g.dims));
  if (p.scale_ok) set(kMetricScale, MetricScaleError(p.dims, g.dims));
  if (metric_ok) {
    set(kMetricAdd, AddError(m.pred_keypoints, g.keypoints_3d));
    set(kMetricAddS, AddSError(m.pred_keypoints, g.keypoints_3d));
  }
  return m;
}

// Throws unless `pred` holds the predictions of the frame `gt` (check_frame_keys).
void CheckFrameKeys(const FrameAnnotation& gt, const FramePrediction& pred, const std::string& source) {
  if (pred.frame_index != gt.frame_index) {
    throw InputError(source, "predictions.frame_index",
                     "predictions for frame " + std::to_string(gt.frame_index) + ", got frame " +
                         std::to_string(pred.frame_index));
  }
  if (!pred.dataset.empty() && !gt.scene.empty() && pred.dataset != gt.scene) {
    throw InputError(source, "predictions.dataset",
                     "predictions for dataset '" + gt.scene + "', got '" + pred.dataset + "'");
  }
}

// Category -> (GT object indices, prediction indices), sorted by name.
using CategoryGroups = std::map<std::string, std::pair<std::vector<size_t>, std::vector<size_t>>>;

// Groups the frame's target GT objects and its predictions by category,
// validating each (ValidateGt; a finite score and a category).
CategoryGroups GroupByCategory(const FrameAnnotation& gt, const FramePrediction& pred,
                               const std::string& source) {
  CategoryGroups groups;
  for (size_t i = 0; i < gt.objects.size(); ++i) {
    const ObjectAnnotation& obj = gt.objects[i];
    if (!obj.is_target) continue;
    ValidateGt(obj, i, source);
    groups[obj.category].first.push_back(i);
  }
  for (size_t k = 0; k < pred.objects.size(); ++k) {
    const PredictedObject& p = pred.objects[k];
    const std::string key = "predictions.objects[" + std::to_string(k) + "]";
    if (!std::isfinite(p.score)) throw InputError(source, key + ".score", "a finite score");
    const std::string& category = p.category.empty() ? gt.category : p.category;
    if (category.empty())
      throw InputError(source, key + ".category", "a category (the frame has none to default to)");
    groups[category].second.push_back(k);
  }
  return groups;
}

// What one category's evaluation of one frame reads and writes.
struct CategoryFrame {
  const FrameAnnotation& gt;
  const FramePrediction& pred;
  const EvalOptions& o;
  const std::string& category;
  const std::vector<size_t>& gt_idx;
  const std::vector<size_t>& pred_idx;
  long long seq = 0;
  int dataset_idx = 0;
  int category_idx = 0;
};

// The category's GT objects in the frame: normalised keypoints, which are kept
// (visible enough), and whether the frame counts for the category (a kept
// object with its centre inside the image, in front of the camera).
struct CategoryGt {
  std::vector<Keypoints2> norm;
  std::vector<bool> kept;
  long long n_kept = 0;
  bool counted = false;
};

CategoryGt SelectGt(const CategoryFrame& f) {
  const int width = f.gt.intrinsics.width, height = f.gt.intrinsics.height;
  CategoryGt c;
  c.norm.resize(f.gt_idx.size());
  c.kept.resize(f.gt_idx.size());
  for (size_t i = 0; i < f.gt_idx.size(); ++i) {
    const ObjectAnnotation& g = f.gt.objects[f.gt_idx[i]];
    c.norm[i] = NormalizeKeypoints(g.keypoints_2d, width, height);
    c.kept[i] = g.visible_fraction > f.o.visibility_threshold;
    if (!c.kept[i]) continue;
    ++c.n_kept;
    const Vec2& ct = c.norm[i][0];
    if (ct.x() > 0.0 && ct.x() < 1.0 && ct.y() > 0.0 && ct.y() < 1.0 && g.keypoints_3d[0].z() > 0.0)
      c.counted = true;
  }
  return c;
}

// The category's predictions as matching inputs, and their matches: nearest
// (every prediction that can match) and, under the strict protocol, strict
// (usable predictions only, one per GT).
struct CategoryMatches {
  std::vector<MatchInput> inputs;
  std::vector<bool> pose_ok, usable;
  std::vector<MatchResult> nearest, strict;
};

CategoryMatches MatchCategory(const CategoryFrame& f, const CategoryGt& c) {
  const int width = f.gt.intrinsics.width, height = f.gt.intrinsics.height;
  const size_t n = f.pred_idx.size();
  CategoryMatches m;
  m.inputs.resize(n);
  m.pose_ok.resize(n);
  m.usable.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const PredictedObject& p = f.pred.objects[f.pred_idx[k]];
    m.pose_ok[k] = p.PoseOk();
    m.usable[k] = m.pose_ok[k] && PredictionUsable(p);
    m.inputs[k].confidence = p.score;
    if (m.usable[k]) {
      m.inputs[k].corners_norm = NormalizeKeypoints(p.kps_pnp, width, height);
    } else {
      Keypoints2 det = ZeroKeypoints2();
      m.inputs[k].can_match = DetectorKeypoints(p, &det);
      m.inputs[k].corners_norm = NormalizeKeypoints(det, width, height);
    }
  }
  m.nearest = MatchPredictions(m.inputs, c.norm, c.kept, false);
  if (f.o.protocol == Protocol::kStrict) {
    std::vector<MatchInput> only_usable = m.inputs;
    for (size_t k = 0; k < m.inputs.size(); ++k) only_usable[k].can_match = m.usable[k];
    m.strict = MatchPredictions(only_usable, c.norm, c.kept, true);
  }
  return m;
}

// One prediction's record, its measurement and the GT object it was measured against.
struct ScoredPrediction {
  PredictionRecord record;
  Measurement meas;
  const ObjectAnnotation* matched_gt = nullptr;
};

// The record of the category's k-th prediction: its outcome and confidence, and
// for a match its metrics (gt_boxes caches the fitted GT boxes).
ScoredPrediction ScorePrediction(const CategoryFrame& f, const CategoryGt& c, const CategoryMatches& m,
                                 size_t k, std::vector<std::optional<Box3>>* gt_boxes) {
  const EvalOptions& o = f.o;
  const PredictedObject& p = f.pred.objects[f.pred_idx[k]];
  ScoredPrediction s;
  PredictionRecord& r = s.record;
  r.category_idx = f.category_idx;
  r.dataset_idx = f.dataset_idx;
  r.frame_index = f.gt.frame_index;
  r.frame_seq = f.seq;
  r.prediction_index = static_cast<int>(f.pred_idx[k]);
  r.pose_status = p.pose_status;
  r.gt_index = m.nearest[k].gt_index;
  r.scale_ok = p.scale_ok;
  for (int mi = 0; mi < kNumMetrics; ++mi) r.values[mi] = o.WorstValue(static_cast<Metric>(mi));
  const MatchResult& near = m.nearest[k];
  if (!m.pose_ok[k]) {
    r.outcome = PredictionOutcome::kPoseFailed;
    r.confidence = p.score;
  } else if (!m.usable[k]) {
    r.outcome = PredictionOutcome::kInvalid;
    r.confidence = p.score;
  } else {
    const MatchOutcome mo = o.protocol == Protocol::kStrict ? m.strict[k].outcome : near.outcome;
    if (mo == MatchOutcome::kMatched) {
      r.outcome = PredictionOutcome::kMatched;
      r.confidence = p.score;
      const size_t gi = static_cast<size_t>(near.gt_index);
      s.matched_gt = &f.gt.objects[f.gt_idx[gi]];
      if (!(*gt_boxes)[gi]) (*gt_boxes)[gi] = FitBox(s.matched_gt->keypoints_3d);
      s.meas = Measure(p, m.inputs[k].corners_norm, *s.matched_gt, c.norm[gi], *(*gt_boxes)[gi],
                       f.gt.intrinsics, o);
      r.values = s.meas.values;
      r.measured = s.meas.measured;
    } else if (mo == MatchOutcome::kDuplicate) {
      r.outcome = PredictionOutcome::kDuplicate;
      r.confidence = p.score;
    } else {
      r.outcome = PredictionOutcome::kUnmatched;
      r.confidence = o.unmatched_confidence_zero ? 0.0 : p.score;
    }
  }
  return s;
}

// The records file's line of the category's k-th prediction.
OrderedJson PredictionLine(const CategoryFrame& f, const CategoryMatches& m, size_t k,
                           const ScoredPrediction& s) {
  const PredictedObject& p = f.pred.objects[f.pred_idx[k]];
  const PredictionRecord& r = s.record;
  const MatchResult& near = m.nearest[k];
  OrderedJson j;
  j["type"] = "prediction";
  j["frame_seq"] = f.seq;
  j["dataset"] = f.gt.scene;
  j["frame_index"] = f.gt.frame_index;
  j["category"] = f.category;
  j["prediction_index"] = r.prediction_index;
  j["outcome"] = PredictionOutcomeName(r.outcome);
  j["gt_instance_id"] = near.gt_index >= 0 ? f.gt.objects[f.gt_idx[near.gt_index]].instance_id : -1;
  j["gt_index"] = near.gt_index;
  j["match_distance"] = near.gt_index >= 0 ? near.distance : 0.0;
  j["confidence"] = r.confidence;
  j["score"] = p.score;
  j["pose_status"] = PoseStatusName(p.pose_status);
  j["scale_ok"] = p.scale_ok;
  j["symmetry_rotations"] = s.meas.symmetry_rotations;
  j["best_rotation_deg"] = s.meas.best_rotation_rad * 180.0 / M_PI;
  OrderedJson measured = OrderedJson::array();
  for (int mi = 0; mi < kNumMetrics; ++mi) {
    j[MetricName(static_cast<Metric>(mi))] = r.values[mi];
    if (r.Measured(static_cast<Metric>(mi))) measured.push_back(MetricName(static_cast<Metric>(mi)));
  }
  j["measured"] = measured;
  j["pred_keypoints_3d"] =
      KeypointsOrNull(m.usable[k] ? (s.matched_gt ? &s.meas.pred_keypoints : &p.kps_3d_cam) : nullptr);
  j["gt_keypoints_3d"] = KeypointsOrNull(s.matched_gt ? &s.matched_gt->keypoints_3d : nullptr);
  return j;
}

// Evaluates one category of one frame into `records` (counts and prediction
// records); with `lines` non-null also appends the records file's category
// entry of the frame line and its prediction lines.
void EvaluateCategory(const CategoryFrame& f, RecordSet* records, OrderedJson* frame_categories,
                      std::vector<OrderedJson>* lines) {
  FrameCounts& fc = records->counts[f.category_idx];
  fc.frames += 1;
  fc.predictions += static_cast<long long>(f.pred_idx.size());
  const CategoryGt c = SelectGt(f);
  if (lines) {
    OrderedJson e;
    e["category"] = f.category;
    e["counted"] = c.counted;
    e["gt_objects"] = static_cast<long long>(f.gt_idx.size());
    e["gt_kept"] = c.n_kept;
    e["predictions"] = static_cast<long long>(f.pred_idx.size());
    frame_categories->push_back(e);
  }
  if (!c.counted) {
    fc.predictions_skipped += static_cast<long long>(f.pred_idx.size());
    return;
  }
  fc.frames_counted += 1;
  fc.gt_objects += static_cast<long long>(f.gt_idx.size());
  fc.gt_kept += c.n_kept;
  if (f.pred_idx.empty()) return;

  const CategoryMatches m = MatchCategory(f, c);
  std::vector<std::optional<Box3>> gt_boxes(f.gt_idx.size());
  for (size_t k = 0; k < f.pred_idx.size(); ++k) {
    const ScoredPrediction s = ScorePrediction(f, c, m, k, &gt_boxes);
    records->predictions.push_back(s.record);
    if (lines) lines->push_back(PredictionLine(f, m, k, s));
  }
}

}  // namespace

Evaluator::Evaluator(const EvalOptions& options) {
  options.Check();
  records_.options = options;
}

void Evaluator::SetRecordsOutput(std::ostream* out) {
  records_out_ = out;
  if (out) WriteJsonLine(*out, RecordsHeaderJson(records_.options));
}

void Evaluator::AddFrame(const FrameAnnotation& gt, const FramePrediction& pred) {
  const EvalOptions& o = records_.options;
  const std::string source =
      (gt.scene.empty() ? std::string("<scene>") : gt.scene) + " frame " + std::to_string(gt.frame_index);
  // ---- Validate everything before changing any state. ----
  if (o.check_frame_keys) CheckFrameKeys(gt, pred, source);
  gt.intrinsics.Check(source, "intrinsics");
  const CategoryGroups groups = GroupByCategory(gt, pred, source);

  // ---- Evaluate. ----
  const long long seq = records_.frames++;
  const int dataset_idx = records_.DatasetIndex(gt.scene);
  OrderedJson frame_categories = OrderedJson::array();
  std::vector<OrderedJson> prediction_lines;
  for (const auto& [category, members] : groups) {
    const CategoryFrame f{gt,       pred,          o,
                          category, members.first, members.second,
                          seq,      dataset_idx,   records_.CategoryIndex(category)};
    EvaluateCategory(f, &records_, &frame_categories, records_out_ ? &prediction_lines : nullptr);
  }
  if (records_out_) {
    OrderedJson f;
    f["type"] = "frame";
    f["frame_seq"] = seq;
    f["dataset"] = gt.scene;
    f["frame_index"] = gt.frame_index;
    f["categories"] = frame_categories;
    WriteJsonLine(*records_out_, f);
    for (const auto& line : prediction_lines) WriteJsonLine(*records_out_, line);
  }
}

// ---------------------------------------------------------------------------
// Report.

namespace {

// Rank order (centerpose, strict): confidence descending, ties by (dataset,
// frame index, prediction index, frame position), which does not depend on the
// order frames were added or shards merged. Means are summed in this order too,
// so that they are bit-identical whatever the shard order. objectron keeps the
// frame order.
std::vector<const PredictionRecord*> RankPredictions(const RecordSet& set,
                                                     const std::vector<const PredictionRecord*>& recs) {
  std::vector<const PredictionRecord*> ranked = recs;
  if (set.options.protocol != Protocol::kObjectron) {
    std::stable_sort(ranked.begin(), ranked.end(), [&](const PredictionRecord* a, const PredictionRecord* b) {
      if (a->confidence != b->confidence) return a->confidence > b->confidence;
      if (a->dataset_idx != b->dataset_idx) {
        const int c = set.datasets[a->dataset_idx].compare(set.datasets[b->dataset_idx]);
        if (c != 0) return c < 0;
      }
      if (a->frame_index != b->frame_index) return a->frame_index < b->frame_index;
      if (a->prediction_index != b->prediction_index) return a->prediction_index < b->prediction_index;
      return a->frame_seq < b->frame_seq;
    });
  }
  return ranked;
}

// The outcome counts of the ranked predictions, and their mean 2D error over all
// of them (cr->mean_error_2d_all).
void CountOutcomes(const std::vector<const PredictionRecord*>& ranked, CategoryReport* cr) {
  PredictionCounts& pc = cr->predictions;
  double sum_2d_all = 0.0;
  // GTs already matched, as (dataset, frame, GT index): the second and later
  // matches of one GT are shared_gt.
  std::set<std::tuple<int, long long, int>> matched_gts;
  for (const PredictionRecord* r : ranked) {
    ++pc.evaluated;
    sum_2d_all += r->values[kMetricError2d];
    switch (r->outcome) {
      case PredictionOutcome::kMatched:
        ++pc.matched;
        if (!r->scale_ok) ++pc.scale_failed;
        if (r->gt_index >= 0 && !matched_gts.emplace(r->dataset_idx, r->frame_index, r->gt_index).second) {
          ++pc.shared_gt;
        }
        break;
      case PredictionOutcome::kUnmatched:
        ++pc.unmatched;
        break;
      case PredictionOutcome::kDuplicate:
        ++pc.duplicates;
        break;
      case PredictionOutcome::kPoseFailed:
        ++pc.pose_failed;
        ++pc.pose_failures[PoseStatusName(r->pose_status)];
        break;
      case PredictionOutcome::kInvalid:
        ++pc.invalid;
        break;
    }
  }
  if (pc.evaluated > 0) cr->mean_error_2d_all = sum_2d_all / static_cast<double>(pc.evaluated);
}

// AP of metric mi at threshold thr: objectron over the frames in frame order
// (recs), the others over the ranked predictions.
double MetricAp(const EvalOptions& o, int mi, double thr, const std::vector<const PredictionRecord*>& recs,
                const std::vector<const PredictionRecord*>& ranked, double num_gt) {
  const bool higher = MetricHigherIsBetter(static_cast<Metric>(mi));
  if (o.protocol == Protocol::kObjectron) {
    std::vector<std::pair<long long, long long>> per_frame;
    long long current = -1;
    for (const PredictionRecord* r : recs) {
      if (r->frame_seq != current) {
        per_frame.emplace_back(0, 0);
        current = r->frame_seq;
      }
      if (IsHit(r->values[mi], thr, higher)) {
        ++per_frame.back().first;
      } else {
        ++per_frame.back().second;
      }
    }
    return FrameOrderAveragePrecision(per_frame, num_gt);
  }
  std::vector<char> hits(ranked.size());
  for (size_t k = 0; k < ranked.size(); ++k) hits[k] = IsHit(ranked[k]->values[mi], thr, higher) ? 1 : 0;
  return RankedAveragePrecision(hits, num_gt);
}

CategoryReport ReportCategory(const RecordSet& set, int cidx,
                              const std::vector<const PredictionRecord*>& recs) {
  const EvalOptions& o = set.options;
  CategoryReport cr;
  cr.category = set.categories[cidx];
  cr.frames = set.counts[cidx];
  cr.gt_denominator = o.protocol == Protocol::kObjectron ? cr.frames.gt_objects : cr.frames.gt_kept;
  const std::vector<const PredictionRecord*> ranked = RankPredictions(set, recs);
  CountOutcomes(ranked, &cr);

  const double num_gt = static_cast<double>(cr.gt_denominator);
  for (int mi = 0; mi < kNumMetrics; ++mi) {
    const Metric m = static_cast<Metric>(mi);
    MetricResult& mr = cr.metrics[mi];
    mr.thresholds = LinspaceThresholds(o.MaxValue(m));
    double sum = 0.0;
    for (const PredictionRecord* r : ranked) {
      if (r->outcome == PredictionOutcome::kMatched && r->Measured(m)) {
        sum += r->values[mi];
        ++mr.mean_count;
      }
    }
    if (mr.mean_count > 0) mr.mean = sum / static_cast<double>(mr.mean_count);
    if (!(num_gt > 0.0)) continue;
    ThresholdArray ap{};
    for (int t = 0; t < kNumThresholds; ++t) ap[t] = MetricAp(o, mi, mr.thresholds[t], recs, ranked, num_gt);
    mr.ap = ap;
  }
  return cr;
}

void AddCounts(FrameCounts* a, const FrameCounts& b) {
  a->frames += b.frames;
  a->frames_counted += b.frames_counted;
  a->gt_objects += b.gt_objects;
  a->gt_kept += b.gt_kept;
  a->predictions += b.predictions;
  a->predictions_skipped += b.predictions_skipped;
}

void AddCounts(PredictionCounts* a, const PredictionCounts& b) {
  a->evaluated += b.evaluated;
  a->matched += b.matched;
  a->unmatched += b.unmatched;
  a->duplicates += b.duplicates;
  a->shared_gt += b.shared_gt;
  a->pose_failed += b.pose_failed;
  a->invalid += b.invalid;
  a->scale_failed += b.scale_failed;
  for (const auto& [k, v] : b.pose_failures) a->pose_failures[k] += v;
}

}  // namespace

EvalReport ComputeReport(const RecordSet& set) {
  EvalReport rep;
  rep.options = set.options;
  rep.frames = set.frames;
  std::vector<std::vector<const PredictionRecord*>> by_category(set.categories.size());
  for (const PredictionRecord& r : set.predictions) by_category[r.category_idx].push_back(&r);
  std::vector<int> order(set.categories.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return set.categories[a] < set.categories[b]; });
  for (int c : order) rep.categories.push_back(ReportCategory(set, c, by_category[c]));

  // Mean row.
  CategoryReport& mean = rep.mean;
  mean.category = "mean";
  std::array<ThresholdArray, kNumMetrics> ap_sum{};
  std::array<int, kNumMetrics> ap_n{}, mean_n{};
  std::array<double, kNumMetrics> mean_sum{};
  double all2d_sum = 0.0;
  int all2d_n = 0;
  for (int mi = 0; mi < kNumMetrics; ++mi) {
    mean.metrics[mi].thresholds = LinspaceThresholds(set.options.MaxValue(static_cast<Metric>(mi)));
  }
  for (const CategoryReport& cr : rep.categories) {
    AddCounts(&mean.frames, cr.frames);
    AddCounts(&mean.predictions, cr.predictions);
    mean.gt_denominator += cr.gt_denominator;
    if (cr.mean_error_2d_all) {
      all2d_sum += *cr.mean_error_2d_all;
      ++all2d_n;
    }
    for (int mi = 0; mi < kNumMetrics; ++mi) {
      const MetricResult& mr = cr.metrics[mi];
      if (mr.ap) {
        for (int t = 0; t < kNumThresholds; ++t) ap_sum[mi][t] += (*mr.ap)[t];
        ++ap_n[mi];
      }
      if (mr.mean) {
        mean_sum[mi] += *mr.mean;
        ++mean_n[mi];
      }
      mean.metrics[mi].mean_count += mr.mean_count;
    }
  }
  for (int mi = 0; mi < kNumMetrics; ++mi) {
    if (ap_n[mi] > 0) {
      ThresholdArray a;
      for (int t = 0; t < kNumThresholds; ++t) a[t] = ap_sum[mi][t] / ap_n[mi];
      mean.metrics[mi].ap = a;
    }
    if (mean_n[mi] > 0) mean.metrics[mi].mean = mean_sum[mi] / mean_n[mi];
  }
  if (all2d_n > 0) mean.mean_error_2d_all = all2d_sum / all2d_n;
  return rep;
}

}  // namespace cpsim
