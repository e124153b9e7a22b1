// bench_dataset: one dataset frame end to end, and its file encoders on their
// own (docs/performance.md, "Rendering").
//
//   build-perf/bench/bench_dataset --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Scene: DemoScene(640, 480) with the soft key light only (the scene of
// BM_RenderFrame/lights:1 in bench_render), 4 spp, shadows on. Benchmarks:
//   BM_FrameWithGroundTruth/threads:T/zip:Z  what `cpsim render` does per frame: RenderScene
//                                      construction, Render(), ComputeGroundTruth
//                                      (keypoint occlusion rays, RenderAlone per
//                                      object) and WriteFrame (PNG + depth EXR +
//                                      id EXR + annotation JSON, atomic renames)
//                                      into a temporary folder. The issue-6 target
//                                      "640x480, 4 spp, shadows, all ground truth
//                                      written <= 40 ms on 2 threads" is this one.
//   BM_RenderOnly/threads:T            RenderScene construction + Render() of the same frame;
//   BM_GroundTruth/threads:T           ComputeGroundTruth alone;
//   BM_WriteFrame/threads:T            WriteFrame alone (the files of one frame, T threads);
//   BM_EncodePng/level:L               PNG encoding of the 8-bit frame at zlib level L, -1 = fast (bytes
//   counter); BM_WriteExrDepth/zip:Z, BM_WriteExrId  one EXR file (ZIP or uncompressed, as WriteFrame writes
//   it); BM_EncodeMugFrame/file:F           PNG fast / level 1, depth EXR ZIP / none of a 600x800
//                                      built-in mug frame (what `cpsim run` writes);
//   BM_WriteAnnotation                 the annotation JSON.
//   BM_PeerFrame/part:P                one core's work for a frame of the scene matched to
//                                      Blender Cycles (bench/peer_matched.yaml, tools/bench-peer;
//                                      512x512, 4 spp, one sun), frames 0..7 in turn: P = 0 the
//                                      whole frame as `cpsim render` makes it (RenderOneFrame +
//                                      WriteFrame), 1 sampling + RenderScene construction,
//                                      2 Render(), 3 ComputeGroundTruth, 4 WriteFrame (files),
//                                      5 the frame's Embree rays alone (bench/raw_rays.h: the
//                                      floor of part 2).
// After the runs the program prints a summary of the medians.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <benchmark/benchmark.h>

#include "bench/median_reporter.h"
#include "bench/raw_rays.h"
#include "pipeline/core/annotation.h"
#include "pipeline/core/exr_io.h"
#include "sim/dataset/ground_truth.h"
#include "sim/dataset/render_job.h"
#include "sim/dataset/writer.h"
#include "sim/render/demo_scene.h"
#include "sim/render/renderer.h"
#include "sim/scene/sampler.h"
#include "sim/scene/scene_spec.h"

namespace {

namespace fs = std::filesystem;
using cpsim::sim::RenderedFrame;
using cpsim::sim::RenderOptions;
using cpsim::sim::RenderScene;
using cpsim::sim::SceneInstance;

SceneInstance KeyLightScene() {
  SceneInstance s = cpsim::sim::DemoScene(640, 480);
  s.lights.resize(1);  // the soft directional key light
  return s;
}

// A fresh, per-process scratch folder (removed at exit).
const fs::path& Scratch() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("cpsim_bench_dataset." + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d / "frames");
    return d;
  }();
  return dir;
}

struct Rendered {
  SceneInstance scene;
  RenderedFrame frame;
  cpsim::FrameAnnotation annotation;
};

const Rendered& OneFrame() {
  static const Rendered r = [] {
    Rendered out;
    out.scene = KeyLightScene();
    RenderOptions o;
    o.threads = 2;
    const RenderScene rs(out.scene, o);
    out.frame = rs.Render();
    out.annotation = cpsim::sim::ComputeGroundTruth(out.scene, rs, out.frame);
    return out;
  }();
  return r;
}

// range(0): threads (renderer and file writer); range(1): 1 = depth EXR ZIP (the default), 0 = uncompressed.
void BM_FrameWithGroundTruth(benchmark::State& state) {
  const SceneInstance scene = KeyLightScene();
  RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  cpsim::sim::WriteOptions write;  // the defaults of `cpsim render`
  write.threads = options.threads;
  if (state.range(1) == 0) write.depth_compression = cpsim::sim::WriteOptions::DepthCompression::kNone;
  for (auto _ : state) {
    const RenderScene rs(scene, options);
    const RenderedFrame frame = rs.Render();
    cpsim::FrameAnnotation a = cpsim::sim::ComputeGroundTruth(scene, rs, frame);
    cpsim::sim::WriteFrame(Scratch(), std::move(a), frame, write);
  }
}
BENCHMARK(BM_FrameWithGroundTruth)
    ->ArgNames({"threads", "zip"})
    ->Args({1, 1})
    ->Args({2, 1})
    ->Args({2, 0})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// WriteFrame alone (PNG + depth EXR + id EXR + annotation, default settings) on T threads.
void BM_WriteFrame(benchmark::State& state) {
  const Rendered& r = OneFrame();
  cpsim::sim::WriteOptions write;
  write.threads = static_cast<int>(state.range(0));
  for (auto _ : state) cpsim::sim::WriteFrame(Scratch(), r.annotation, r.frame, write);
}
BENCHMARK(BM_WriteFrame)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_RenderOnly(benchmark::State& state) {
  const SceneInstance scene = KeyLightScene();
  RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const RenderScene rs(scene, options);
    benchmark::DoNotOptimize(rs.Render().rgb.data());
  }
}
BENCHMARK(BM_RenderOnly)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_GroundTruth(benchmark::State& state) {
  const Rendered& r = OneFrame();
  RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  const RenderScene rs(r.scene, options);
  for (auto _ : state)
    benchmark::DoNotOptimize(cpsim::sim::ComputeGroundTruth(r.scene, rs, r.frame).objects.size());
}
BENCHMARK(BM_GroundTruth)->ArgName("threads")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_EncodePng(benchmark::State& state) {
  const Rendered& r = OneFrame();
  size_t bytes = 0;
  for (auto _ : state) bytes = cpsim::sim::EncodePng(r.frame, static_cast<int>(state.range(0))).size();
  state.counters["bytes"] = static_cast<double>(bytes);
}
// level -1: WriteOptions::kPngFast (the default).
BENCHMARK(BM_EncodePng)
    ->ArgName("level")
    ->Arg(-1)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Arg(6)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// range(0): 1 = ZIP (the default), 0 = uncompressed.
void BM_WriteExrDepth(benchmark::State& state) {
  const Rendered& r = OneFrame();
  cpsim::ExrImage depth;
  depth.width = r.frame.width;
  depth.height = r.frame.height;
  depth.compress = state.range(0) == 1;
  depth.channels.push_back(cpsim::ExrChannel{"Z", cpsim::ExrChannel::Type::kFloat, r.frame.depth, {}});
  const fs::path file = Scratch() / "depth.exr";
  for (auto _ : state) cpsim::WriteExr(file, depth);
  state.counters["bytes"] = static_cast<double>(fs::file_size(file));
}
BENCHMARK(BM_WriteExrDepth)->ArgName("zip")->Arg(1)->Arg(0)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_WriteExrId(benchmark::State& state) {
  const Rendered& r = OneFrame();
  cpsim::ExrImage ids;
  ids.width = r.frame.width;
  ids.height = r.frame.height;
  ids.channels.push_back(cpsim::ExrChannel{"id", cpsim::ExrChannel::Type::kUint, {}, r.frame.instance_id});
  const fs::path file = Scratch() / "id.exr";
  for (auto _ : state) cpsim::WriteExr(file, ids);
  state.counters["bytes"] = static_cast<double>(fs::file_size(file));
}
BENCHMARK(BM_WriteExrId)->UseRealTime()->Unit(benchmark::kMillisecond);

// The encoders on a frame of what `cpsim run` writes: built-in mug scene,
// frame 0 (600 x 800, sensor noise). range(0): 0 = PNG fast, 1 = PNG level 1,
// 2 = depth EXR ZIP, 3 = depth EXR uncompressed.
void BM_EncodeMugFrame(benchmark::State& state) {
  static const cpsim::sim::RenderedDatasetFrame mug = [] {
    const cpsim::sim::SceneSpec spec = cpsim::sim::BuiltinScene("mug");
    return cpsim::sim::RenderOneFrame(spec, spec.seed, 0, 2);
  }();
  const long long which = state.range(0);
  cpsim::ExrImage depth;
  depth.width = mug.frame.width;
  depth.height = mug.frame.height;
  depth.compress = which == 2;
  depth.channels.push_back(cpsim::ExrChannel{"Z", cpsim::ExrChannel::Type::kFloat, mug.frame.depth, {}});
  const fs::path file = Scratch() / "mug.depth.exr";
  size_t bytes = 0;
  for (auto _ : state) {
    if (which <= 1) {
      bytes = cpsim::sim::EncodePng(mug.frame, which == 0 ? cpsim::sim::WriteOptions::kPngFast : 1).size();
    } else {
      cpsim::WriteExr(file, depth);
    }
  }
  if (which >= 2) bytes = fs::file_size(file);
  state.counters["bytes"] = static_cast<double>(bytes);
  state.SetLabel(which == 0 ? "png fast" : which == 1 ? "png 1" : which == 2 ? "depth zip" : "depth none");
}
BENCHMARK(BM_EncodeMugFrame)->ArgName("file")->DenseRange(0, 3)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_WriteAnnotation(benchmark::State& state) {
  const Rendered& r = OneFrame();
  const fs::path file = Scratch() / "annotation.json";
  for (auto _ : state) cpsim::WriteFrameAnnotation(file, r.annotation);
}
BENCHMARK(BM_WriteAnnotation)->UseRealTime()->Unit(benchmark::kMicrosecond);

// ---------------------------------------------------------------------------
// The scene matched to Blender Cycles (tools/bench-peer), one thread per part:
// `cpsim render` keeps as many frames in flight as it has threads, so a
// frame's cost on T cores is about its one-thread cost / T.

const cpsim::sim::SceneSpec& PeerSpec() {
  static const cpsim::sim::SceneSpec spec =
      cpsim::sim::ReadSceneFile(fs::path(CPSIM_SOURCE_DIR) / "bench" / "peer_matched.yaml");
  return spec;
}

constexpr int kPeerFrames = 8;

struct PeerRendered {
  SceneInstance instance;
  std::unique_ptr<RenderScene> scene;
  RenderedFrame frame;
  cpsim::FrameAnnotation annotation;
};

const std::vector<PeerRendered>& PeerRenders() {
  static const std::vector<PeerRendered> all = [] {
    std::vector<PeerRendered> out(kPeerFrames);
    RenderOptions o;
    o.threads = 1;
    for (int i = 0; i < kPeerFrames; ++i) {
      PeerRendered& r = out[static_cast<size_t>(i)];
      r.instance = cpsim::sim::SampleFrame(PeerSpec(), PeerSpec().seed, i);
      r.scene = std::make_unique<RenderScene>(r.instance, o);
      r.frame = r.scene->Render();
      r.annotation = cpsim::sim::ComputeGroundTruth(r.instance, *r.scene, r.frame);
    }
    return out;
  }();
  return all;
}

void BM_PeerFrame(benchmark::State& state) {
  const int part = static_cast<int>(state.range(0));
  const cpsim::sim::SceneSpec& spec = PeerSpec();
  const std::vector<PeerRendered>& renders = PeerRenders();
  cpsim::sim::WriteOptions write;  // the defaults of `cpsim render`
  write.threads = 1;
  RenderOptions one;
  one.threads = 1;
  long long i = 0;
  for (auto _ : state) {
    const int f = static_cast<int>(i++ % kPeerFrames);
    const PeerRendered& r = renders[static_cast<size_t>(f)];
    switch (part) {
      case 0: {
        cpsim::sim::RenderedDatasetFrame d = cpsim::sim::RenderOneFrame(spec, spec.seed, f, 1);
        cpsim::sim::WriteFrame(Scratch(), std::move(d.annotation), d.frame, write);
        break;
      }
      case 1: {
        const RenderScene rs(cpsim::sim::SampleFrame(spec, spec.seed, f), one);
        benchmark::DoNotOptimize(rs.EmbreeTopLevelScene());
        break;
      }
      case 2:
        benchmark::DoNotOptimize(r.scene->Render().rgb.data());
        break;
      case 3:
        benchmark::DoNotOptimize(
            cpsim::sim::ComputeGroundTruth(r.instance, *r.scene, r.frame).objects.size());
        break;
      case 4:
        cpsim::sim::WriteFrame(Scratch(), r.annotation, r.frame, write);
        break;
      default: {
        long long rays = 0;
        benchmark::DoNotOptimize(cpsim::bench::RawFramePass(*r.scene, 1, &rays));
        break;
      }
    }
  }
}
BENCHMARK(BM_PeerFrame)->ArgName("part")->DenseRange(0, 5)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  cpsim::bench::MedianReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  std::printf("\nDataset frame (medians of this run; ms):\n");
  std::printf("  frame + ground truth + files, 2 threads: %8.2f  (target <= 40)\n",
              reporter.Ms("BM_FrameWithGroundTruth/threads:2/zip:1/real_time"));
  std::printf("  the same, depth EXR uncompressed:        %8.2f\n",
              reporter.Ms("BM_FrameWithGroundTruth/threads:2/zip:0/real_time"));
  std::printf("  frame + ground truth + files, 1 thread:  %8.2f\n",
              reporter.Ms("BM_FrameWithGroundTruth/threads:1/zip:1/real_time"));
  std::printf("  of which render (build + Render), 2 thr: %8.2f\n",
              reporter.Ms("BM_RenderOnly/threads:2/real_time"));
  std::printf("  ground truth, 2 threads:                 %8.2f\n",
              reporter.Ms("BM_GroundTruth/threads:2/real_time"));
  std::printf("  files (WriteFrame), 1 / 2 threads:       %8.2f %8.2f\n",
              reporter.Ms("BM_WriteFrame/threads:1/real_time"),
              reporter.Ms("BM_WriteFrame/threads:2/real_time"));
  std::printf("  PNG fast / level 1 / 3 / 6:              %8.2f %8.2f %8.2f %8.2f\n",
              reporter.Ms("BM_EncodePng/level:-1/real_time"), reporter.Ms("BM_EncodePng/level:1/real_time"),
              reporter.Ms("BM_EncodePng/level:3/real_time"), reporter.Ms("BM_EncodePng/level:6/real_time"));
  std::printf("  depth EXR zip / none, id EXR, JSON:      %8.2f %8.2f %8.2f %8.3f\n",
              reporter.Ms("BM_WriteExrDepth/zip:1/real_time"),
              reporter.Ms("BM_WriteExrDepth/zip:0/real_time"), reporter.Ms("BM_WriteExrId/real_time"),
              reporter.Ms("BM_WriteAnnotation/real_time"));
  const double peer = reporter.Ms("BM_PeerFrame/part:0/real_time");
  std::printf(
      "\nFrame of the scene matched to Blender (bench/peer_matched.yaml, 512x512, 4 spp; one core, ms):\n");
  std::printf(
      "  whole frame as cpsim render makes it:    %8.2f  (on 2 cores, frames in flight: about %.1f)\n", peer,
      peer / 2.0);
  std::printf("  sampling + scene build / Render() / ground truth / files: %8.2f %8.2f %8.2f %8.2f\n",
              reporter.Ms("BM_PeerFrame/part:1/real_time"), reporter.Ms("BM_PeerFrame/part:2/real_time"),
              reporter.Ms("BM_PeerFrame/part:3/real_time"), reporter.Ms("BM_PeerFrame/part:4/real_time"));
  std::printf("  the frame's Embree rays alone (floor of Render()):         %8.2f\n",
              reporter.Ms("BM_PeerFrame/part:5/real_time"));
  std::error_code ec;
  fs::remove_all(Scratch(), ec);
  return 0;
}
