#include "pipeline/infer/frame_infer.h"

#include <cmath>
#include <utility>

#include "pipeline/core/error.h"

namespace cpsim {

void FrameInferOptions::Check() const {
  decode.Check();
  pose.Check();
  plane.Check();
  depth.Check();
  if (scale == ScaleMethod::kHeight && !(known_height_m > 0.0 && std::isfinite(known_height_m))) {
    throw InputError("infer options", "key 'known_height_m'",
                     "a positive, finite object height in metres with scale = height");
  }
}

OrderedJson FrameInferOptions::ToJson() const {
  OrderedJson j;
  j["strategy"] = StrategyName(decode.strategy);
  j["decode"] = decode.ToJson();
  j["dims"] = DimsSourceName(pose.dims_source);
  j["post_checks"] = pose.pnp.reference_post_checks;
  j["scale"] = ScaleMethodName(scale);
  if (scale == ScaleMethod::kHeight) j["height_m"] = known_height_m;
  if (scale == ScaleMethod::kGroundTruth) j["gt_scale"] = GtScaleModeName(gt_scale);
  return j;
}

void InferSummary::Add(const InferSummary& other) {
  frames += other.frames;
  detections += other.detections;
  for (const auto& [status, n] : other.pose_status) pose_status[status] += n;
  for (const auto& [status, n] : other.scale_status) scale_status[status] += n;
}

const ObjectAnnotation* NearestTarget(const FrameAnnotation& gt, const PredictedObject& detection) {
  const ObjectAnnotation* best = nullptr;
  double best_d = 0.0;
  const Intrinsics& k = gt.intrinsics;
  for (const auto& o : gt.objects) {
    if (!o.is_target) continue;
    double d = 0.0;
    for (int j = 0; j < kNumVertices; ++j) {
      d += (k.Normalize(detection.kps_displacement_mean[j]) - k.Normalize(o.keypoints_2d[j + 1]))
               .squaredNorm();
    }
    if (best == nullptr || d < best_d) {
      best = &o;
      best_d = d;
    }
  }
  return best;
}

PredictedObject PredictObject(const Detection& d, const FrameAnnotation& frame,
                              const FrameInferOptions& options, const DepthImageView& depth,
                              InferSummary* summary) {
  PredictedObject p;
  p.category = frame.category;
  FillPredictedObject(d, &p);
  PoseInput input;
  input.points_px = d.points;
  input.vertex_indices = d.point_vertex;
  input.predicted_relative_dims = d.obj_scale;
  input.category = frame.category;
  const ObjectAnnotation* nearest = NearestTarget(frame, p);
  if (nearest != nullptr) input.gt_relative_dims = nearest->relative_dims;
  PoseResult pose;
  if (options.pose.dims_source == DimsSource::kGroundTruth && nearest == nullptr) {
    pose.status = PoseStatus::kNotRun;
    pose.message = "no ground-truth target for the oracle dims";
  } else {
    pose = EstimatePose(input, frame.intrinsics, options.pose);
  }
  ScaleResult scale;
  const ScaleResult* scale_ptr = nullptr;
  if (pose.ok() && options.scale != ScaleMethod::kNone) {
    switch (options.scale) {
      case ScaleMethod::kPlane:
        scale = ScaleFromGroundPlane(pose, frame.ground_plane, options.plane);
        break;
      case ScaleMethod::kHeight:
        scale = ScaleFromHeight(pose, options.known_height_m);
        break;
      case ScaleMethod::kDepth:
        scale = ScaleFromDepth(pose, frame.intrinsics, depth, options.depth);
        break;
      case ScaleMethod::kGroundTruth:
        if (nearest != nullptr) {
          scale = ScaleFromGroundTruth(pose, *nearest, options.gt_scale);
        } else {
          scale.status = ScaleStatus::kNoTarget;
          scale.message = "no ground-truth target";
        }
        break;
      case ScaleMethod::kNone:
        break;
    }
    scale_ptr = &scale;
    const PoseResult scaled = ApplyScale(pose, scale);
    if (scale.ok() && !PoseWithinBounds(scaled)) {
      // A factor that puts the box beyond what a prediction can hold (a 1e4 m
      // known height on a tiny box, say) is a failed recovery, not an output.
      scale.status = ScaleStatus::kOutOfRange;
      scale.factor = 1.0;
      scale.message = "the scaled pose is out of range (beyond +-1e6 m)";
    } else {
      pose = scaled;
    }
  }
  FillPrediction(pose, scale_ptr, &p);
  p.scale_method = ScaleMethodName(options.scale);
  if (summary != nullptr) {
    ++summary->detections;
    ++summary->pose_status[PoseStatusName(pose.status)];
    if (scale_ptr != nullptr)
      ++summary->scale_status[scale.ok() ? std::string("ok") : scale.method + ": failed"];
  }
  return p;
}

FramePrediction InferFrame(const Heads& heads, const FrameAnnotation& frame, const FrameInferOptions& options,
                           const FrameInput& input, InferSummary* summary) {
  options.Check();
  Decoder decoder(options.decode);
  const DecodeResult decoded = decoder.Decode(heads, static_cast<std::uint64_t>(input.frame_index));
  DepthImageView depth = input.depth;
  if (options.scale == ScaleMethod::kDepth && !decoded.detections.empty() && depth.data == nullptr &&
      input.load_depth) {
    depth = input.load_depth();
  }
  FramePrediction out;
  out.dataset = input.dataset;
  out.frame_index = input.frame_index;
  out.objects.reserve(decoded.detections.size());
  for (const Detection& d : decoded.detections)
    out.objects.push_back(PredictObject(d, frame, options, depth, summary));
  if (summary != nullptr) ++summary->frames;
  return out;
}

}  // namespace cpsim
