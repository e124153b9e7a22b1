#include "sim/dataset/render_job.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/parallel.h"
#include "sim/dataset/in_order.h"
#include "sim/render/renderer.h"
#include "sim/scene/sampler.h"

namespace fs = std::filesystem;

namespace cpsim::sim {

ProgressMode ParseProgressMode(const std::string& name, const std::string& source) {
  if (name == "auto") return ProgressMode::kAuto;
  if (name == "bar") return ProgressMode::kBar;
  if (name == "lines") return ProgressMode::kLines;
  if (name == "none") return ProgressMode::kNone;
  throw InputError(source, "", "one of auto, bar, lines, none, got '" + name + "'");
}

void RenderJobOptions::Check() const {
  if (out.empty()) throw InputError("--out", "", "an output folder");
  if (frames < 1 || frames > kMaxFrames) {
    throw InputError(
        "--frames", "",
        "a frame count in [1, " + std::to_string(kMaxFrames) + "], got " + std::to_string(frames));
  }
  if (threads < 0 || threads > 1024) throw InputError("--threads", "", "a thread count in [0, 1024]");
  if (resume && force) throw InputError("--resume/--force", "", "at most one of --resume and --force");
  write.Check();
}

DatasetManifest MakeManifest(const SceneSpec& spec, std::uint64_t seed, long long frames,
                             const WriteOptions& write, bool images_partial) {
  const ExportFormat format = write.format;
  DatasetManifest m;
  m.scene = spec.name;
  m.category = spec.category;
  m.seed = seed;
  m.frame_count = frames;
  m.layout = ExportFormatName(format);
  m.extra["writer"] = "cpsim";
  m.extra["scene_file"] = "scene.yaml";
  m.extra["image"] = {{"width", spec.image.width}, {"height", spec.image.height}};
  // The encoder settings: a resumed or sharded dataset must not mix encodings.
  m.extra["encoding"] = {
      {"png_compression", write.png_compression == WriteOptions::kPngFast
                              ? std::string("fast")
                              : std::to_string(write.png_compression)},
      {"depth_compression", write.depth_compression == WriteOptions::DepthCompression::kZip ? "zip" : "none"},
      {"depth", write.write_depth},
      {"instance", write.write_instance}};
  // Only where it applies, so that a dataset with every picture has the
  // manifest bytes it always had.
  if (images_partial) m.extra["images"] = "partial";
  return m;
}

bool ManifestImagesPartial(const DatasetManifest& manifest) {
  const auto it = manifest.extra.find("images");
  return it != manifest.extra.end() && it->is_string() && it->get<std::string>() == "partial";
}

RenderedDatasetFrame RenderOneFrame(const SceneSpec& spec, std::uint64_t seed, long long frame_index,
                                    int threads, const GroundTruthOptions& gt_options, bool images) {
  const SceneInstance instance = SampleFrame(spec, seed, frame_index);
  RenderOptions render_options;
  render_options.threads = threads;
  render_options.geometry_only = !images;
  // Without images only the annotation is written: its visible counts and
  // modal boxes need the pixel-centre rays where objects can be, no others.
  render_options.object_pixels_only = !images;
  const RenderScene scene(instance, render_options);
  RenderedDatasetFrame out;
  out.frame = scene.Render();
  out.annotation = ComputeGroundTruth(instance, scene, out.frame, gt_options);
  return out;
}

namespace {

class Progress {
 public:
  Progress(ProgressMode mode, std::ostream& out, std::string label, long long total)
      : out_(out), label_(std::move(label)), total_(total), start_(Clock::now()), last_(start_) {
    if (mode == ProgressMode::kAuto)
      mode = isatty(STDERR_FILENO) && &out == &std::cerr ? ProgressMode::kBar : ProgressMode::kLines;
    mode_ = mode;
  }
  void Update(long long done, bool final = false) {
    if (mode_ == ProgressMode::kNone) return;
    const auto now = Clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (!final && mode_ == ProgressMode::kLines && since < 5.0) return;
    if (!final && mode_ == ProgressMode::kBar && since < 0.1) return;
    last_ = now;
    const double rate = elapsed > 0 ? done / elapsed : 0.0;
    const double eta = rate > 0 ? (total_ - done) / rate : 0.0;
    char buf[256];
    if (mode_ == ProgressMode::kBar) {
      const int width = 30;
      const int filled = total_ > 0 ? static_cast<int>(width * done / total_) : width;
      std::string bar(static_cast<size_t>(filled), '#');
      bar.resize(width, '.');
      std::snprintf(buf, sizeof(buf), "\r%s [%s] %lld/%lld frames  %.1f frames/s  ETA %.0f s ",
                    label_.c_str(), bar.c_str(), done, total_, rate, eta);
      out_ << buf << (final ? "\n" : "") << std::flush;
    } else {
      std::snprintf(buf, sizeof(buf), "%s: %lld/%lld frames, %.1f frames/s, ETA %.0f s", label_.c_str(), done,
                    total_, rate, eta);
      out_ << buf << "\n" << std::flush;
    }
  }

 private:
  using Clock = std::chrono::steady_clock;
  std::ostream& out_;
  std::string label_;
  long long total_;
  ProgressMode mode_ = ProgressMode::kLines;
  Clock::time_point start_;
  Clock::time_point last_;
};

// Prepares the output folder (see RenderDataset for the rules). manifest_text:
// the dataset with every picture; partial_text: the same with some frames
// without pictures (either is the same dataset). Returns true when the folder
// holds a manifest that says "images": "partial".
bool PrepareDatasetDir(const RenderJobOptions& o, const std::string& manifest_text,
                       const std::string& partial_text, const std::string& scene_text) {
  const fs::path manifest_path = o.out / "manifest.json";
  std::error_code ec;
  const bool exists_nonempty =
      fs::exists(o.out, ec) && fs::is_directory(o.out, ec) && !fs::is_empty(o.out, ec);
  if (exists_nonempty && !o.force) {
    const bool has_manifest = fs::exists(manifest_path);
    const std::string existing = has_manifest ? ReadFileBytes(manifest_path) : std::string();
    const bool same = has_manifest && (existing == manifest_text || existing == partial_text);
    if (o.resume || o.shard.count > 1) {
      if (has_manifest && !same) {
        throw InputError(
            manifest_path.string(), "",
            "the manifest of the same scene, seed, frame count, format and encoder options to resume "
            "or fill shards (this folder holds a different dataset; pass --force to replace it)");
      }
      const fs::path scene_path = o.out / "scene.yaml";
      if (has_manifest && fs::exists(scene_path, ec) &&
          ReadFileBytes(scene_path, kMaxSceneBytes, "the dataset's resolved scene") != scene_text) {
        throw InputError(
            scene_path.string(), "",
            "the same resolved scene to resume or fill shards (the scene file changed since this "
            "dataset was rendered: its frames would mix two scenes; render into a new folder)");
      }
      if (!has_manifest && o.resume) {
        throw InputError(o.out.string(), "", "a cpsim dataset folder to resume (no manifest.json)");
      }
      if (!has_manifest) {
        // Another shard may be creating the dataset right now: accept only its files.
        for (const auto& e : fs::directory_iterator(o.out)) {
          const std::string name = e.path().filename().string();
          const bool ours = name == "frames" || name == "centerpose" || name == "dope" ||
                            name.rfind("manifest.json", 0) == 0 || name.rfind("scene.yaml", 0) == 0 ||
                            name.rfind(kOutputMarkerName, 0) == 0;
          if (!ours)
            throw InputError(o.out.string(), "", "an empty folder or a dataset of the same scene for shards");
        }
      }
      PrepareOutputDir(o.out, false, true, "dataset");
      return has_manifest && existing == partial_text;
    }
  }
  PrepareOutputDir(o.out, o.force, false, "dataset");
  return false;
}

// Throws unless options.only_frames (when given) names frames of an existing
// dataset (resume) in [0, frames).
void CheckOnlyFrames(const RenderJobOptions& options) {
  if (options.only_frames.empty()) return;
  if (!options.resume)
    throw InputError("render options", "only_frames", "resume (frames of an existing dataset)");
  for (long long i : options.only_frames) {
    if (i < 0 || i >= options.frames) {
      throw InputError(
          "render options", "only_frames",
          "frame indices in [0, " + std::to_string(options.frames) + "), got " + std::to_string(i));
    }
  }
}

// The frames a call renders and the ones it keeps (already complete).
struct FramePlan {
  std::vector<long long> to_render;  // sorted
  std::vector<long long> kept;
  bool kept_lacking = false;  // a kept frame has no picture and this call renders none
};

// This shard's frames: options.only_frames, or every frame but the complete
// ones (resume, shards). Kept frames are verified, and those without a picture
// are rendered again when this call renders pictures.
FramePlan PlanFrames(const RenderJobOptions& options) {
  FramePlan plan;
  std::vector<long long>& frames_to_render = plan.to_render;
  std::vector<long long>& kept = plan.kept;
  if (!options.only_frames.empty()) {
    const std::set<long long> wanted(options.only_frames.begin(), options.only_frames.end());
    for (long long i : wanted) {
      if (options.shard.Owns(i)) frames_to_render.push_back(i);
    }
  } else {
    for (long long i = 0; i < options.frames; ++i) {
      if (!options.shard.Owns(i)) continue;
      if ((options.resume || options.shard.count > 1) &&
          fs::exists(options.out / "frames" / (FrameStem(i) + ".json"))) {
        kept.push_back(i);
        continue;
      }
      frames_to_render.push_back(i);
    }
  }
  // Kept frames are verified, not trusted, before anything is written: each
  // parses and its images decode at the annotated size (a truncated or
  // replaced file is refused with one line).
  std::vector<char> kept_without_rgb(kept.size(), 0);
  ParallelFor(static_cast<long long>(kept.size()), options.threads, [&](long long k) {
    const FrameAnnotation a = VerifyDatasetFrame(options.out, kept[static_cast<size_t>(k)]);
    kept_without_rgb[static_cast<size_t>(k)] = a.rgb_file.empty() ? 1 : 0;
  });
  // A kept frame without its picture is rendered again with one (same
  // depth, ids and annotation; the PNG added).
  std::vector<long long> still_kept;
  for (size_t k = 0; k < kept.size(); ++k) {
    if (!kept_without_rgb[k]) {
      still_kept.push_back(kept[k]);
    } else if (options.images) {
      frames_to_render.push_back(kept[k]);
    } else {
      still_kept.push_back(kept[k]);
      plan.kept_lacking = true;
    }
  }
  kept.swap(still_kept);
  std::sort(frames_to_render.begin(), frames_to_render.end());
  return plan;
}

// Renders and writes `frames_to_render`, counting them in result->rendered.
void RenderFrames(const SceneSpec& spec, std::uint64_t seed, const RenderJobOptions& options,
                  const std::vector<long long>& frames_to_render, Progress& progress,
                  RenderJobResult* result) {
  // Frames in flight: `workers` frames side by side, each traced, encoded and
  // written (its image files, through temporary names) by one worker on its
  // share of the threads: threads / workers, and for the last frames, which
  // have fewer frames beside them, threads / (frames left), so that the
  // cores a finished worker leaves go to the frames still running (the tail
  // of a job is not one frame on one thread). The annotations, which mark frames complete, are
  // written in frame order by whichever worker completes the next frame in
  // order, so the files and their order of appearance are those of a serial
  // loop. A worker waits before starting a frame more than 4 * workers frames
  // ahead of the last complete one (bounded memory). An error stops the job
  // at the lowest failing frame: the frames after it stop, every frame before
  // it (also one still being traced when the error came) runs to its end and
  // is complete (--resume continues from them), whatever the schedule.
  const long long n = static_cast<long long>(frames_to_render.size());
  const int threads = ResolveThreads(options.threads);
  const int workers = static_cast<int>(std::max<long long>(1, std::min<long long>(threads, n)));
  InOrderCommit<FrameAnnotation> order(4LL * workers, [&](long long, FrameAnnotation&& a) {
    WriteFrameAnnotation(options.out / "frames" / (FrameStem(a.frame_index) + ".json"), a);
    ++result->rendered;
    progress.Update(result->rendered);
  });
  ParallelFor(n, workers, [&](long long k) {
    if (!order.WaitToStart(k)) return;
    try {
      const long long i = frames_to_render[static_cast<size_t>(k)];
      // Frames are claimed in order, so n - k frames are left from k on: the
      // last frames get more threads (the cores of the workers that find no
      // frame left; until the frames before them end, the threads outnumber
      // the cores, which costs a few context switches, not throughput).
      const int per_frame = std::max(1, threads / static_cast<int>(std::min<long long>(workers, n - k)));
      WriteOptions write = options.write;
      write.threads = per_frame;
      RenderedDatasetFrame f = RenderOneFrame(spec, seed, i, per_frame, options.ground_truth, options.images);
      FrameAnnotation named = WriteFrameFiles(options.out, std::move(f.annotation), f.frame, write);
      order.Finish(k, std::move(named));
    } catch (...) {
      order.Fail(k);
      throw;
    }
  });
}

}  // namespace

RenderJobResult RenderDataset(const SceneSpec& spec_in, const RenderJobOptions& options) {
  options.Check();
  CheckOnlyFrames(options);
  SceneSpec spec = spec_in;
  const std::uint64_t seed = options.seed.value_or(spec.seed);
  spec.seed = seed;
  spec.Check();
  const std::string manifest_text = DumpJson(ToJson(MakeManifest(spec, seed, options.frames, options.write)));
  const std::string partial_text =
      DumpJson(ToJson(MakeManifest(spec, seed, options.frames, options.write, true)));
  const std::string scene_text = ResolvedSceneYaml(spec);
  const bool was_partial = PrepareDatasetDir(options, manifest_text, partial_text, scene_text);

  std::ostream& log = options.log ? *options.log : std::cerr;
  RenderJobResult result;
  const bool fill_only = !options.only_frames.empty();
  const FramePlan plan = PlanFrames(options);
  result.skipped = static_cast<long long>(plan.kept.size());
  // The manifest says "partial" while any frame may lack its picture; it
  // becomes the full one when this call leaves every frame of the dataset
  // with one (one shard, every frame considered, images rendered).
  const bool makes_partial = (!options.images && !plan.to_render.empty()) || plan.kept_lacking;
  const bool ends_complete =
      !makes_partial && !fill_only && options.shard.count == 1 && (options.images || !was_partial);
  const bool starts_partial = makes_partial || was_partial;
  WriteFileAtomic(options.out / "manifest.json", starts_partial ? partial_text : manifest_text);
  WriteFileAtomic(options.out / "scene.yaml", scene_text);
  Progress progress(options.progress, log, options.label.empty() ? spec.name : options.label,
                    static_cast<long long>(plan.to_render.size()));
  const auto start = std::chrono::steady_clock::now();
  RenderFrames(spec, seed, options, plan.to_render, progress, &result);
  if (starts_partial && ends_complete) WriteFileAtomic(options.out / "manifest.json", manifest_text);
  progress.Update(result.rendered, true);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

FrameAnnotation VerifyDatasetFrame(const fs::path& dir, long long frame_index) {
  const fs::path json = dir / "frames" / (FrameStem(frame_index) + ".json");
  const FrameAnnotation a = ReadFrameAnnotation(json);
  if (a.frame_index != frame_index) {
    throw InputError(json.string(), "key 'frame_index'",
                     "expected " + std::to_string(frame_index) + " (the frame of this file name), got " +
                         std::to_string(a.frame_index));
  }
  // Each image file: its recorded CRC-32 (when the annotation has one), its
  // decode and its size (ReadFrameRgb, ReadFrameExr).
  if (!a.rgb_file.empty()) ReadFrameRgb(dir, a);
  for (const char* key : {"depth", "instance", "normals"}) {
    if (!ImageFileName(a, key).empty()) ReadFrameExr(dir, a, key);
  }
  return a;
}

namespace {
// Throws InputError unless frame i's annotation and the image files it names
// have the same bytes in the dataset folders a and b.
void CheckSameFrameFiles(const fs::path& a, const fs::path& b, long long i) {
  const std::string stem = FrameStem(i);
  const fs::path ja = a / "frames" / (stem + ".json");
  const fs::path jb = b / "frames" / (stem + ".json");
  std::vector<std::string> names = {stem + ".json"};
  const FrameAnnotation annotation = ReadFrameAnnotation(ja);
  for (const std::string* n :
       {&annotation.rgb_file, &annotation.depth_file, &annotation.instance_file, &annotation.normals_file}) {
    if (!n->empty()) names.push_back(*n);
  }
  for (const std::string& name : names) {
    const fs::path fa = a / "frames" / name;
    const fs::path fb = b / "frames" / name;
    if (ReadFileBytes(fa, kMaxImageBytes, "a frame file") !=
        ReadFileBytes(fb, kMaxImageBytes, "a frame file")) {
      throw InputError(fb.string(), "",
                       "the same bytes as " + fa.string() + " (both shards hold frame " + std::to_string(i) +
                           ": overlapping shards must agree)");
    }
  }
}
// Writes the merged dataset into the prepared folder `out` (MergeDatasets).
void WriteMergedFiles(const std::vector<fs::path>& shards, const std::vector<int>& owner,
                      const DatasetManifest& manifest, const std::string& manifest_text,
                      const std::string& scene_text, const fs::path& out);
}  // namespace

void MergeDatasets(const std::vector<fs::path>& shards, const fs::path& out, bool force) {
  if (shards.empty()) throw InputError("cpsim merge", "", "at least one shard folder");
  std::vector<NamedPath> inputs;
  for (size_t k = 0; k < shards.size(); ++k) inputs.push_back({"shard " + std::to_string(k + 1), shards[k]});
  CheckOutputApart({"--out", out}, inputs);
  std::string manifest_text;
  std::string scene_text;
  for (const auto& s : shards) {
    const fs::path m = s / "manifest.json";
    if (!fs::exists(m)) throw InputError(s.string(), "", "a cpsim dataset folder (no manifest.json)");
    DatasetManifestFromJson(ReadJsonFile(m), JsonPath(m.string()));  // validates
    const std::string text = ReadFileBytes(m);
    const std::string scene = ReadFileBytes(s / "scene.yaml", kMaxSceneBytes, "the shard's resolved scene");
    if (manifest_text.empty()) {
      manifest_text = text;
      scene_text = scene;
    } else if (text != manifest_text) {
      throw InputError(m.string(), "",
                       "the same manifest as " + (shards[0] / "manifest.json").string() +
                           " (shards of one dataset: same scene, seed, frames, format, encoding)");
    } else if (scene != scene_text) {
      throw InputError(
          (s / "scene.yaml").string(), "",
          "the same resolved scene as " + (shards[0] / "scene.yaml").string() + " (shards of one dataset)");
    }
  }
  const DatasetManifest manifest = DatasetManifestFromJson(Json::parse(manifest_text), JsonPath("manifest"));
  // Every frame must be complete in some shard (the first shard holding it is
  // used). Checked frame by frame and failing at the first missing one: a
  // manifest may claim up to 10^8 frames, so no full scan before the check.
  std::vector<int> owner;
  for (long long i = 0; i < manifest.frame_count; ++i) {
    int o = -1;
    for (size_t k = 0; k < shards.size(); ++k) {
      if (!fs::exists(shards[k] / "frames" / (FrameStem(i) + ".json"))) continue;
      if (o < 0) {
        o = static_cast<int>(k);
      } else {
        // Overlapping shards must hold the same frame, byte for byte.
        CheckSameFrameFiles(shards[static_cast<size_t>(o)], shards[k], i);
      }
    }
    if (o < 0) {
      throw InputError(shards[0].string(), "",
                       "every frame in some shard (frame " + std::to_string(i) +
                           " is in none; render it with --shard and --resume)");
    }
    owner.push_back(o);
  }
  // Every frame kept is verified (it parses, its images read at the annotated size).
  ParallelFor(manifest.frame_count, 0, [&](long long i) {
    VerifyDatasetFrame(shards[static_cast<size_t>(owner[static_cast<size_t>(i)])], i);
  });
  std::error_code ec;
  const bool existed = fs::exists(out, ec);
  PrepareOutputDir(out, force, false, "dataset");
  try {
    WriteMergedFiles(shards, owner, manifest, manifest_text, scene_text, out);
  } catch (...) {
    if (!existed) fs::remove_all(out, ec);  // bad input leaves no partial output
    throw;
  }
}

namespace {

void WriteMergedFiles(const std::vector<fs::path>& shards, const std::vector<int>& owner,
                      const DatasetManifest& manifest, const std::string& manifest_text,
                      const std::string& scene_text, const fs::path& out) {
  WriteFileAtomic(out / "manifest.json", manifest_text);
  WriteFileAtomic(out / "scene.yaml", scene_text);
  // The files of each (shard, sub-folder), by frame stem (the name up to its
  // first '.'), listed once: a per-frame scan would be quadratic in the frames.
  std::map<std::pair<size_t, std::string>, std::map<std::string, std::vector<fs::path>>> listing;
  for (size_t k = 0; k < shards.size(); ++k) {
    for (const char* sub : {"frames", "centerpose", "dope"}) {
      const fs::path dir = shards[k] / sub;
      if (!fs::exists(dir)) continue;
      auto& by_stem = listing[{k, sub}];
      for (const auto& e : fs::directory_iterator(dir)) {
        const std::string name = e.path().filename().string();
        if (IsTempName(name)) continue;
        by_stem[name.substr(0, name.find('.'))].push_back(e.path());
      }
    }
  }
  for (long long i = 0; i < manifest.frame_count; ++i) {
    const size_t k = static_cast<size_t>(owner[static_cast<size_t>(i)]);
    const std::string stem = FrameStem(i);
    for (const char* sub : {"frames", "centerpose", "dope"}) {
      const auto l = listing.find({k, sub});
      if (l == listing.end()) continue;
      const auto f = l->second.find(stem);
      if (f == l->second.end()) continue;
      // Copy every file of this frame; the annotation last.
      std::vector<fs::path> files = f->second;
      std::sort(files.begin(), files.end(), [&](const fs::path& a, const fs::path& b) {
        const bool aj = std::string(sub) == "frames" && a.filename() == stem + ".json";
        const bool bj = std::string(sub) == "frames" && b.filename() == stem + ".json";
        if (aj != bj) return bj;
        return a < b;
      });
      for (const auto& file : files) WriteFileAtomic(out / sub / file.filename(), ReadFileBytes(file));
    }
  }
}

}  // namespace

}  // namespace cpsim::sim
