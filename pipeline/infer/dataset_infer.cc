#include "pipeline/infer/dataset_infer.h"

#include <opencv2/imgcodecs.hpp>

#include <mutex>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_file_check.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"
#include "pipeline/core/prediction_shards.h"
#include "pipeline/heads/npy_io.h"

namespace fs = std::filesystem;

namespace cpsim {

void InferOptions::Check() const {
  head_options.Check();
  decode.Check();
  pose.Check();
  plane.Check();
  depth.Check();
  if (scale == ScaleMethod::kHeight && !(known_height_m > 0.0 && std::isfinite(known_height_m))) {
    throw InputError("--height", "", "a positive object height in metres with --scale height");
  }
  FrameInferOptions::Check();
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
}

OrderedJson InferOptions::ToJson() const {
  OrderedJson j;
  j["heads"] = heads.ToString();
  j["input_size"] = {head_options.input_width, head_options.input_height};
  j["resize"] = ResizeModeName(head_options.resize);
  j["synthetic_overrides"] = head_options.synthetic_overrides;
  j["seed"] = head_options.seed;
  const OrderedJson frame_options = FrameInferOptions::ToJson();
  for (const auto& [key, value] : frame_options.items()) j[key] = value;
  return j;
}

namespace {

struct FrameJob {
  const DatasetIndex* dataset;
  long long frame_index;
};

// Reads one frame (annotation, image if the source needs it), produces and
// optionally dumps its heads, and runs the per-frame pipeline (InferFrame).
FramePrediction InferDatasetFrame(const FrameJob& job, const HeadSource& source, const InferOptions& options,
                                  InferSummary* summary, std::mutex* summary_mutex) {
  const DatasetIndex& ds = *job.dataset;
  const FrameAnnotation gt = ds.ReadFrame(job.frame_index);
  HeadRequest request;
  request.annotation = &gt;
  request.dataset = ds.manifest.scene;
  request.frame_index = job.frame_index;
  cv::Mat image;
  if (source.NeedsImage()) {
    image = ReadFrameRgb(ds.root, gt);
    request.image_bgr = &image;
  }
  const Heads heads = source.Produce(request);
  if (!options.dump_heads.empty()) {
    WriteHeadsNpy(HeadsDumpDir(options.dump_heads, ds.manifest.scene, job.frame_index), heads);
  }
  FrameInput input;
  input.dataset = ds.manifest.scene;
  input.frame_index = job.frame_index;
  std::vector<float> depth;
  input.load_depth = [&]() {
    if (gt.depth_file.empty()) {
      throw InputError(ds.AnnotationPath(job.frame_index).string(), "key 'image.depth'",
                       "a depth image for --scale depth (the dataset has none)");
    }
    // The checked frame reader: recorded CRC-32, decode, the annotation's size.
    ExrImage image = ReadFrameExr(ds.root, gt, "depth");
    depth = TakeFloatChannel(image, "Z", (ds.root / "frames" / gt.depth_file).string());
    return DepthImageView{image.width, image.height, depth.data()};
  };
  InferSummary frame_summary;
  FramePrediction out = InferFrame(heads, gt, options, input, &frame_summary);
  if (summary != nullptr) {
    std::lock_guard<std::mutex> lock(*summary_mutex);
    summary->Add(frame_summary);
  }
  return out;
}

}  // namespace

std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets,
                                           const InferOptions& options, InferSummary* summary) {
  options.Check();
  const std::unique_ptr<HeadSource> source = MakeHeadSource(options.heads, options.head_options);
  return InferDatasets(datasets, *source, options, summary);
}

std::vector<FramePrediction> InferDatasets(const std::vector<DatasetIndex>& datasets,
                                           const HeadSource& source, const InferOptions& options,
                                           InferSummary* summary) {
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
    out[static_cast<size_t>(n)] =
        InferDatasetFrame(jobs[static_cast<size_t>(n)], source, options, summary, &summary_mutex);
  });
  return out;
}

InferSummary RunInference(const fs::path& data, const fs::path& out, const InferOptions& options,
                          bool force) {
  options.Check();
  // Nothing that is read may be written over: checked before anything is touched.
  std::vector<NamedPath> inputs = {{"--data", data}};
  if (!options.heads.path.empty()) inputs.push_back({"--heads", options.heads.path});
  CheckOutputApart({"--out", out}, inputs);
  if (!options.dump_heads.empty()) CheckOutputApart({"--dump-heads", options.dump_heads}, inputs);
  const std::vector<DatasetIndex> datasets = OpenDatasets(data);
  const std::unique_ptr<HeadSource> source = MakeHeadSource(options.heads, options.head_options);
  // Both output folders (--out and --dump-heads, which may lie inside --out) are
  // checked before inference writes anything, and removed again if it fails on
  // bad input, so that a failed command leaves no partial output.
  std::error_code ec;
  const bool out_existed = fs::exists(out, ec);
  const bool dump_existed = !options.dump_heads.empty() && fs::exists(options.dump_heads, ec);
  PrepareOutputDir(out, force, false, "predictions");
  InferSummary summary;
  try {
    if (!options.dump_heads.empty()) PrepareOutputDir(options.dump_heads, force, false, "heads");
    const std::vector<FramePrediction> predictions = InferDatasets(datasets, *source, options, &summary);
    PredictionMeta meta;
    meta.info = options.ToJson();
    meta.info["data"] = data.string();
    if (options.shard.count > 1)
      meta.info["shard"] = PredictionShardJson(options.shard, CountFrames(datasets));
    WritePredictions(out, meta, predictions);
  } catch (...) {
    if (!dump_existed && !options.dump_heads.empty()) fs::remove_all(options.dump_heads, ec);
    if (!out_existed) fs::remove_all(out, ec);
    throw;
  }
  return summary;
}

bool InferReadsImages(const InferOptions& infer) {
  return infer.heads.kind == HeadSourceSpec::Kind::kOnnx || infer.scale == ScaleMethod::kDepth;
}

}  // namespace cpsim
