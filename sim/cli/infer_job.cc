#include "sim/cli/infer_job.h"

#include <opencv2/imgcodecs.hpp>

#include <mutex>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_file_check.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/prediction_shards.h"
#include "pipeline/heads/npy_io.h"

namespace fs = std::filesystem;

namespace cpsim::cli {

std::string ScaleMethodName(ScaleMethod m) {
  switch (m) {
    case ScaleMethod::kPlane: return "plane";
    case ScaleMethod::kHeight: return "height";
    case ScaleMethod::kDepth: return "depth";
    case ScaleMethod::kGroundTruth: return "gt";
    case ScaleMethod::kNone: return "none";
  }
  return "none";
}

ScaleMethod ParseScaleMethod(const std::string& name, const std::string& source) {
  for (ScaleMethod m : {ScaleMethod::kPlane, ScaleMethod::kHeight, ScaleMethod::kDepth, ScaleMethod::kGroundTruth,
                        ScaleMethod::kNone}) {
    if (ScaleMethodName(m) == name) return m;
  }
  throw InputError(source, "", "one of plane, height, depth, gt, none, got '" + name + "'");
}

void InferOptions::Check() const {
  head_options.Check();
  decode.Check();
  pose.Check();
  plane.Check();
  depth.Check();
  if (scale == ScaleMethod::kHeight && !(known_height_m > 0.0 && std::isfinite(known_height_m))) {
    throw InputError("--height", "", "a positive object height in metres with --scale height");
  }
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
}

OrderedJson InferOptions::ToJson() const {
  OrderedJson j;
  j["heads"] = heads.ToString();
  j["input_size"] = {head_options.input_width, head_options.input_height};
  j["resize"] = ResizeModeName(head_options.resize);
  j["synthetic_overrides"] = head_options.synthetic_overrides;
  j["seed"] = head_options.seed;
  j["strategy"] = StrategyName(decode.strategy);
  j["decode"] = decode.ToJson();
  j["dims"] = DimsSourceName(pose.dims_source);
  j["post_checks"] = pose.pnp.reference_post_checks;
  j["scale"] = ScaleMethodName(scale);
  if (scale == ScaleMethod::kHeight) j["height_m"] = known_height_m;
  if (scale == ScaleMethod::kGroundTruth) j["gt_scale"] = GtScaleModeName(gt_scale);
  return j;
}

const ObjectAnnotation* NearestTarget(const FrameAnnotation& gt, const PredictedObject& detection) {
  const ObjectAnnotation* best = nullptr;
  double best_d = 0.0;
  const Intrinsics& k = gt.intrinsics;
  for (const auto& o : gt.objects) {
    if (!o.is_target) continue;
    double d = 0.0;
    for (int j = 0; j < kNumVertices; ++j) {
      d += (k.Normalize(detection.kps_displacement_mean[j]) - k.Normalize(o.keypoints_2d[j + 1])).squaredNorm();
    }
    if (best == nullptr || d < best_d) {
      best = &o;
      best_d = d;
    }
  }
  return best;
}

namespace {

struct FrameJob {
  const DatasetIndex* dataset;
  long long frame_index;
};

FramePrediction InferFrame(const FrameJob& job, const HeadSource& source, const InferOptions& options,
                           InferSummary* summary, std::mutex* summary_mutex) {
  const DatasetIndex& ds = *job.dataset;
  const FrameAnnotation gt = ds.ReadFrame(job.frame_index);
  HeadRequest request;
  request.annotation = &gt;
  request.dataset = ds.manifest.scene;
  request.frame_index = job.frame_index;
  cv::Mat image;
  if (source.NeedsImage()) {
    const fs::path rgb = ds.root / "frames" / gt.rgb_file;
    // Checked before decoding: libpng would print its own line for a truncated file.
    const std::string bytes = ReadFileBytes(rgb);
    CheckEncodedImage(bytes, rgb.string());
    image = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                         cv::IMREAD_COLOR);
    if (image.empty()) throw InputError(rgb.string(), "", "a readable image (the frame's rgb file)");
    request.image_bgr = &image;
  }
  const Heads heads = source.Produce(request);
  if (!options.dump_heads.empty()) {
    WriteHeadsNpy(HeadsDumpDir(options.dump_heads, ds.manifest.scene, job.frame_index), heads);
  }
  Decoder decoder(options.decode);
  const DecodeResult decoded = decoder.Decode(heads, static_cast<std::uint64_t>(job.frame_index));

  std::vector<float> depth;
  DepthImageView depth_view;
  if (options.scale == ScaleMethod::kDepth && !decoded.detections.empty()) {
    if (gt.depth_file.empty()) {
      throw InputError(ds.AnnotationPath(job.frame_index).string(), "key 'image.depth'",
                       "a depth image for --scale depth (the dataset has none)");
    }
    int w = 0, h = 0;
    depth = ReadExrFloatChannel(ds.root / "frames" / gt.depth_file, "Z", &w, &h);
    depth_view = DepthImageView{w, h, depth.data()};
  }

  FramePrediction out;
  out.dataset = ds.manifest.scene;
  out.frame_index = job.frame_index;
  for (const Detection& d : decoded.detections) {
    PredictedObject p;
    p.category = gt.category;
    FillPredictedObject(d, &p);
    PoseInput input;
    input.points_px = d.points;
    input.vertex_indices = d.point_vertex;
    input.predicted_relative_dims = d.obj_scale;
    input.category = gt.category;
    const ObjectAnnotation* nearest = NearestTarget(gt, p);
    if (nearest != nullptr) input.gt_relative_dims = nearest->relative_dims;
    PoseResult pose;
    if (options.pose.dims_source == DimsSource::kGroundTruth && nearest == nullptr) {
      pose.status = PoseStatus::kNotRun;
      pose.message = "no ground-truth target for the oracle dims";
    } else {
      pose = EstimatePose(input, gt.intrinsics, options.pose);
    }
    ScaleResult scale;
    const ScaleResult* scale_ptr = nullptr;
    if (pose.ok() && options.scale != ScaleMethod::kNone) {
      switch (options.scale) {
        case ScaleMethod::kPlane: scale = ScaleFromGroundPlane(pose, gt.ground_plane, options.plane); break;
        case ScaleMethod::kHeight: scale = ScaleFromHeight(pose, options.known_height_m); break;
        case ScaleMethod::kDepth: scale = ScaleFromDepth(pose, gt.intrinsics, depth_view, options.depth); break;
        case ScaleMethod::kGroundTruth:
          if (nearest != nullptr) {
            scale = ScaleFromGroundTruth(pose, *nearest, options.gt_scale);
          } else {
            scale.status = "no ground-truth target";
          }
          break;
        case ScaleMethod::kNone: break;
      }
      scale_ptr = &scale;
      pose = ApplyScale(pose, scale);
    }
    FillPrediction(pose, scale_ptr, &p);
    p.scale_method = ScaleMethodName(options.scale);
    if (summary != nullptr) {
      std::lock_guard<std::mutex> lock(*summary_mutex);
      ++summary->detections;
      ++summary->pose_status[PoseStatusName(pose.status)];
      if (scale_ptr != nullptr) ++summary->scale_status[scale.ok ? std::string("ok") : scale.method + ": failed"];
    }
    out.objects.push_back(std::move(p));
  }
  return out;
}

}  // namespace

std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets, const InferOptions& options,
                                           InferSummary* summary) {
  options.Check();
  const std::unique_ptr<HeadSource> source = MakeHeadSource(options.heads, options.head_options);
  return InferDatasets(datasets, *source, options, summary);
}

std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets, const HeadSource& source,
                                           const InferOptions& options, InferSummary* summary) {
  std::vector<FrameJob> jobs;
  long long job_number = 0;  // position in (dataset, frame) order: what --shard splits
  for (const auto& ds : datasets) {
    for (long long i : ds.frames) {
      if (options.shard.Owns(job_number++)) jobs.push_back({&ds, i});
    }
  }
  std::vector<FramePrediction> out(jobs.size());
  std::mutex summary_mutex;
  ParallelFor(static_cast<long long>(jobs.size()), options.threads, [&](long long n) {
    out[static_cast<size_t>(n)] = InferFrame(jobs[static_cast<size_t>(n)], source, options, summary, &summary_mutex);
  });
  if (summary != nullptr) summary->frames += static_cast<long long>(jobs.size());
  return out;
}

InferSummary RunInference(const fs::path& data, const fs::path& out, const InferOptions& options, bool force) {
  options.Check();
  const std::vector<DatasetIndex> datasets = OpenDatasets(data);
  const std::unique_ptr<HeadSource> source = MakeHeadSource(options.heads, options.head_options);
  // Both output folders (--out and --dump-heads, which may lie inside --out) are
  // checked before inference writes anything, and removed again if it fails on
  // bad input, so that a failed command leaves no partial output.
  std::error_code ec;
  const bool out_existed = fs::exists(out, ec);
  const bool dump_existed = !options.dump_heads.empty() && fs::exists(options.dump_heads, ec);
  PrepareOutputDir(out, force, false);
  InferSummary summary;
  try {
    if (!options.dump_heads.empty()) PrepareOutputDir(options.dump_heads, force, false);
    const std::vector<FramePrediction> predictions = InferDatasets(datasets, *source, options, &summary);
    PredictionMeta meta;
    meta.info = options.ToJson();
    meta.info["data"] = data.string();
    if (options.shard.count > 1) meta.info["shard"] = PredictionShardJson(options.shard, CountFrames(datasets));
    WritePredictions(out, meta, predictions);
  } catch (...) {
    if (!dump_existed && !options.dump_heads.empty()) fs::remove_all(options.dump_heads, ec);
    if (!out_existed) fs::remove_all(out, ec);
    throw;
  }
  return summary;
}

}  // namespace cpsim::cli
