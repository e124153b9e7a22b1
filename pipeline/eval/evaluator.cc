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
  if (o.check_frame_keys) {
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
  gt.intrinsics.Check(source, "intrinsics");
  // Category -> (GT object indices, prediction indices), sorted by name.
  std::map<std::string, std::pair<std::vector<size_t>, std::vector<size_t>>> groups;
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

  // ---- Evaluate. ----
  const long long seq = records_.frames++;
  const std::string& dataset = gt.scene;
  const int dataset_idx = records_.DatasetIndex(dataset);
  OrderedJson frame_line;
  OrderedJson frame_categories = OrderedJson::array();
  std::vector<OrderedJson> prediction_lines;
  const int width = gt.intrinsics.width, height = gt.intrinsics.height;

  for (const auto& [category, members] : groups) {
    const std::vector<size_t>& gt_idx = members.first;
    const std::vector<size_t>& pred_idx = members.second;
    const int cidx = records_.CategoryIndex(category);
    FrameCounts& fc = records_.counts[cidx];
    fc.frames += 1;
    fc.predictions += static_cast<long long>(pred_idx.size());

    std::vector<Keypoints2> gt_norm(gt_idx.size());
    std::vector<bool> kept(gt_idx.size());
    long long n_kept = 0;
    bool counted = false;
    for (size_t i = 0; i < gt_idx.size(); ++i) {
      const ObjectAnnotation& g = gt.objects[gt_idx[i]];
      gt_norm[i] = NormalizeKeypoints(g.keypoints_2d, width, height);
      kept[i] = g.visible_fraction > o.visibility_threshold;
      if (!kept[i]) continue;
      ++n_kept;
      const Vec2& c = gt_norm[i][0];
      if (c.x() > 0.0 && c.x() < 1.0 && c.y() > 0.0 && c.y() < 1.0 && g.keypoints_3d[0].z() > 0.0)
        counted = true;
    }
    if (records_out_) {
      OrderedJson e;
      e["category"] = category;
      e["counted"] = counted;
      e["gt_objects"] = static_cast<long long>(gt_idx.size());
      e["gt_kept"] = n_kept;
      e["predictions"] = static_cast<long long>(pred_idx.size());
      frame_categories.push_back(e);
    }
    if (!counted) {
      fc.predictions_skipped += static_cast<long long>(pred_idx.size());
      continue;
    }
    fc.frames_counted += 1;
    fc.gt_objects += static_cast<long long>(gt_idx.size());
    fc.gt_kept += n_kept;
    if (pred_idx.empty()) continue;

    // Matching inputs.
    std::vector<MatchInput> inputs(pred_idx.size());
    std::vector<bool> pose_ok(pred_idx.size()), usable(pred_idx.size());
    for (size_t k = 0; k < pred_idx.size(); ++k) {
      const PredictedObject& p = pred.objects[pred_idx[k]];
      pose_ok[k] = p.PoseOk();
      usable[k] = pose_ok[k] && PredictionUsable(p);
      inputs[k].confidence = p.score;
      if (usable[k]) {
        inputs[k].corners_norm = NormalizeKeypoints(p.kps_pnp, width, height);
      } else {
        Keypoints2 det = ZeroKeypoints2();
        inputs[k].can_match = DetectorKeypoints(p, &det);
        inputs[k].corners_norm = NormalizeKeypoints(det, width, height);
      }
    }
    const std::vector<MatchResult> nearest = MatchPredictions(inputs, gt_norm, kept, false);
    std::vector<MatchResult> strict;
    if (o.protocol == Protocol::kStrict) {
      std::vector<MatchInput> only_usable = inputs;
      for (size_t k = 0; k < inputs.size(); ++k) only_usable[k].can_match = usable[k];
      strict = MatchPredictions(only_usable, gt_norm, kept, true);
    }
    std::vector<std::optional<Box3>> gt_boxes(gt_idx.size());

    for (size_t k = 0; k < pred_idx.size(); ++k) {
      const PredictedObject& p = pred.objects[pred_idx[k]];
      PredictionRecord r;
      r.category_idx = cidx;
      r.dataset_idx = dataset_idx;
      r.frame_index = gt.frame_index;
      r.frame_seq = seq;
      r.prediction_index = static_cast<int>(pred_idx[k]);
      r.pose_status = p.pose_status;
      r.gt_index = nearest[k].gt_index;
      r.scale_ok = p.scale_ok;
      for (int m = 0; m < kNumMetrics; ++m) r.values[m] = o.WorstValue(static_cast<Metric>(m));
      const MatchResult& near = nearest[k];
      Measurement meas;
      const ObjectAnnotation* matched_gt = nullptr;
      if (!pose_ok[k]) {
        r.outcome = PredictionOutcome::kPoseFailed;
        r.confidence = p.score;
      } else if (!usable[k]) {
        r.outcome = PredictionOutcome::kInvalid;
        r.confidence = p.score;
      } else {
        const MatchOutcome mo = o.protocol == Protocol::kStrict ? strict[k].outcome : near.outcome;
        if (mo == MatchOutcome::kMatched) {
          r.outcome = PredictionOutcome::kMatched;
          r.confidence = p.score;
          const size_t gi = static_cast<size_t>(near.gt_index);
          matched_gt = &gt.objects[gt_idx[gi]];
          if (!gt_boxes[gi]) gt_boxes[gi] = FitBox(matched_gt->keypoints_3d);
          meas =
              Measure(p, inputs[k].corners_norm, *matched_gt, gt_norm[gi], *gt_boxes[gi], gt.intrinsics, o);
          r.values = meas.values;
          r.measured = meas.measured;
        } else if (mo == MatchOutcome::kDuplicate) {
          r.outcome = PredictionOutcome::kDuplicate;
          r.confidence = p.score;
        } else {
          r.outcome = PredictionOutcome::kUnmatched;
          r.confidence = o.unmatched_confidence_zero ? 0.0 : p.score;
        }
      }
      records_.predictions.push_back(r);
      if (records_out_) {
        OrderedJson j;
        j["type"] = "prediction";
        j["frame_seq"] = seq;
        j["dataset"] = dataset;
        j["frame_index"] = gt.frame_index;
        j["category"] = category;
        j["prediction_index"] = r.prediction_index;
        j["outcome"] = PredictionOutcomeName(r.outcome);
        j["gt_instance_id"] = near.gt_index >= 0 ? gt.objects[gt_idx[near.gt_index]].instance_id : -1;
        j["gt_index"] = near.gt_index;
        j["match_distance"] = near.gt_index >= 0 ? near.distance : 0.0;
        j["confidence"] = r.confidence;
        j["score"] = p.score;
        j["pose_status"] = PoseStatusName(p.pose_status);
        j["scale_ok"] = p.scale_ok;
        j["symmetry_rotations"] = meas.symmetry_rotations;
        j["best_rotation_deg"] = meas.best_rotation_rad * 180.0 / M_PI;
        OrderedJson measured = OrderedJson::array();
        for (int m = 0; m < kNumMetrics; ++m) {
          j[MetricName(static_cast<Metric>(m))] = r.values[m];
          if (r.Measured(static_cast<Metric>(m))) measured.push_back(MetricName(static_cast<Metric>(m)));
        }
        j["measured"] = measured;
        j["pred_keypoints_3d"] =
            KeypointsOrNull(usable[k] ? (matched_gt ? &meas.pred_keypoints : &p.kps_3d_cam) : nullptr);
        j["gt_keypoints_3d"] = KeypointsOrNull(matched_gt ? &matched_gt->keypoints_3d : nullptr);
        prediction_lines.push_back(std::move(j));
      }
    }
  }
  if (records_out_) {
    OrderedJson f;
    f["type"] = "frame";
    f["frame_seq"] = seq;
    f["dataset"] = dataset;
    f["frame_index"] = gt.frame_index;
    f["categories"] = frame_categories;
    WriteJsonLine(*records_out_, f);
    for (const auto& line : prediction_lines) WriteJsonLine(*records_out_, line);
  }
}

// ---------------------------------------------------------------------------
// Report.

namespace {

CategoryReport ReportCategory(const RecordSet& set, int cidx,
                              const std::vector<const PredictionRecord*>& recs) {
  const EvalOptions& o = set.options;
  CategoryReport cr;
  cr.category = set.categories[cidx];
  cr.frames = set.counts[cidx];
  cr.gt_denominator = o.protocol == Protocol::kObjectron ? cr.frames.gt_objects : cr.frames.gt_kept;
  // Rank order (centerpose, strict): confidence descending, ties by (dataset,
  // frame index, prediction index, frame position), which does not depend on the
  // order frames were added or shards merged. Means are summed in this order too,
  // so that they are bit-identical whatever the shard order. objectron keeps the
  // frame order.
  std::vector<const PredictionRecord*> ranked = recs;
  if (o.protocol != Protocol::kObjectron) {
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
  PredictionCounts& pc = cr.predictions;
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
  if (pc.evaluated > 0) cr.mean_error_2d_all = sum_2d_all / static_cast<double>(pc.evaluated);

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
    const bool higher = MetricHigherIsBetter(m);
    for (int t = 0; t < kNumThresholds; ++t) {
      const double thr = mr.thresholds[t];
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
        ap[t] = FrameOrderAveragePrecision(per_frame, num_gt);
      } else {
        std::vector<char> hits(ranked.size());
        for (size_t k = 0; k < ranked.size(); ++k)
          hits[k] = IsHit(ranked[k]->values[mi], thr, higher) ? 1 : 0;
        ap[t] = RankedAveragePrecision(hits, num_gt);
      }
    }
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
