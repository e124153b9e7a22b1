// bench_render: throughput of the Embree renderer (docs/rendering.md, "Performance").
//
//   build-render/bench/bench_render --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Scene: DemoScene(640, 480) (sim/render/demo_scene.h): 7 objects of every
// primitive type on a table with a backdrop. Benchmarks:
//   BM_RawEmbreePacket16/threads:T  baseline: a bare loop of rtcIntersect16 over
//                                   the renderer's own top-level scene, one
//                                   pixel-centre ray per pixel in 4x4 packets,
//                                   16x16 tiles over T threads;
//   BM_RenderPrimary/threads:T      the renderer's primary-ray pass
//                                   (geometry_only: depth, ids, normals, counts);
//   BM_RenderFrame/...              full frames, 4 spp, shadows on, key light
//                                   only ("key") or all three lights ("3lights"),
//                                   packets or single rays;
//   BM_BuildScene                   RenderScene construction (tessellation + BVHs).
// After the runs the program prints the ratios the targets are stated in, each
// from medians measured in this same process.
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include "pipeline/core/parallel.h"
#include "sim/render/demo_scene.h"
#include "sim/render/renderer.h"

namespace {

using cpsim::sim::DemoScene;
using cpsim::sim::RenderOptions;
using cpsim::sim::RenderScene;
using cpsim::sim::SceneInstance;

SceneInstance KeyLightScene() {
  SceneInstance s = DemoScene(640, 480);
  s.lights.resize(1);  // the soft directional key light
  return s;
}

// The raw Embree loop: no shading, no output but a checksum.
double RawPacketPass(const RenderScene& rs, int threads) {
  const SceneInstance& s = rs.scene();
  const int w = s.intrinsics.width, h = s.intrinsics.height;
  const int tiles_x = (w + 15) / 16, tiles_y = (h + 15) / 16;
  const Eigen::Matrix3f r = s.cam_from_world.Inverse().RotationMatrix().cast<float>();
  const Eigen::Vector3f o = s.cam_from_world.Inverse().translation.cast<float>();
  const float fx = static_cast<float>(s.intrinsics.fx), fy = static_cast<float>(s.intrinsics.fy);
  const float cx = static_cast<float>(s.intrinsics.cx), cy = static_cast<float>(s.intrinsics.cy);
  RTCScene scene = rs.EmbreeTopLevelScene();
  std::vector<double> sums(static_cast<size_t>(tiles_x) * tiles_y, 0.0);
  cpsim::ParallelFor(tiles_x * tiles_y, threads, [&](long long t) {
    const int tx0 = static_cast<int>(t % tiles_x) * 16, ty0 = static_cast<int>(t / tiles_x) * 16;
    double sum = 0.0;
    for (int by = ty0; by < std::min(h, ty0 + 16); by += 4) {
      for (int bx = tx0; bx < std::min(w, tx0 + 16); bx += 4) {
        alignas(64) int valid[16];
        alignas(64) RTCRayHit16 rh;
        for (int l = 0; l < 16; ++l) {
          const int px = bx + (l & 3), py = by + (l >> 2);
          valid[l] = (px < w && py < h) ? -1 : 0;
          const float x = (static_cast<float>(px) - cx) / fx, y = (static_cast<float>(py) - cy) / fy;
          const Eigen::Vector3f d = r.col(0) * x + r.col(1) * y + r.col(2);
          rh.ray.org_x[l] = o.x();
          rh.ray.org_y[l] = o.y();
          rh.ray.org_z[l] = o.z();
          rh.ray.dir_x[l] = d.x();
          rh.ray.dir_y[l] = d.y();
          rh.ray.dir_z[l] = d.z();
          rh.ray.tnear[l] = 0.0f;
          rh.ray.tfar[l] = INFINITY;
          rh.ray.time[l] = 0.0f;
          rh.ray.mask[l] = 0xFFFFFFFFu;
          rh.ray.id[l] = static_cast<unsigned>(l);
          rh.ray.flags[l] = 0;
          rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
        }
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
        rtcIntersect16(valid, scene, &ctx, &rh);
        for (int l = 0; l < 16; ++l) {
          if (valid[l] && rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID) sum += rh.ray.tfar[l];
        }
      }
    }
    sums[t] = sum;
  });
  double total = 0.0;
  for (double v : sums) total += v;
  return total;
}

void BM_RawEmbreePacket16(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const RenderScene rs(KeyLightScene());
  for (auto _ : state) benchmark::DoNotOptimize(RawPacketPass(rs, threads));
  state.counters["Mrays/s"] =
      benchmark::Counter(640.0 * 480.0 * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
// Short (4-8 ms) passes: run each repetition for at least 1 s so that the
// medians are stable on a shared machine.
BENCHMARK(BM_RawEmbreePacket16)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->MinTime(1.0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// range(0): threads; range(1): 1 = also write normals.
void BM_RenderPrimary(benchmark::State& state) {
  RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  options.geometry_only = true;
  SceneInstance s = KeyLightScene();
  s.settings.write_normals = state.range(1) == 1;
  const RenderScene rs(s, options);
  for (auto _ : state) benchmark::DoNotOptimize(rs.Render());
  state.counters["Mrays/s"] =
      benchmark::Counter(640.0 * 480.0 * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RenderPrimary)
    ->ArgNames({"threads", "normals"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 1})
    ->MinTime(1.0)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// range(0): threads; range(1): 1 = packets, 0 = single rays; range(2): 1 = key light only, 3 = all lights.
void BM_RenderFrame(benchmark::State& state) {
  RenderOptions options;
  options.threads = static_cast<int>(state.range(0));
  options.packets = state.range(1) == 1;
  const SceneInstance s = state.range(2) == 1 ? KeyLightScene() : DemoScene(640, 480);
  const RenderScene rs(s, options);
  long long rays = 0;
  for (auto _ : state) {
    const cpsim::sim::RenderedFrame f = rs.Render();
    rays = f.stats.pixel_centre_rays + f.stats.camera_rays + f.stats.shadow_rays;
    benchmark::DoNotOptimize(f.rgb.data());
  }
  state.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RenderFrame)
    ->ArgNames({"threads", "packets", "lights"})
    ->Args({1, 1, 1})
    ->Args({2, 1, 1})
    ->Args({2, 0, 1})
    ->Args({1, 1, 3})
    ->Args({2, 1, 3})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void BM_BuildScene(benchmark::State& state) {
  const SceneInstance s = DemoScene(640, 480);
  for (auto _ : state) {
    const RenderScene rs(s);
    benchmark::DoNotOptimize(rs.GeometryStats().triangles);
  }
}
BENCHMARK(BM_BuildScene)->UseRealTime()->Unit(benchmark::kMillisecond);

// Records the median (or the only) real time of every benchmark.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      const bool single = run.run_type == Run::RT_Iteration && run.repetitions <= 1;
      if (median || single) times_[run.run_name.str()] = run.GetAdjustedRealTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
  // Median time of the one benchmark whose name starts with `prefix` (NaN if none).
  double Get(const std::string& prefix) const {
    double found = NAN;
    for (const auto& [name, t] : times_) {
      if (name.rfind(prefix, 0) == 0) found = t;
    }
    return found;
  }
  const std::map<std::string, double>& times() const { return times_; }

 private:
  std::map<std::string, double> times_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  const double raw2 = reporter.Get("BM_RawEmbreePacket16/threads:2/");
  const double prim2 = reporter.Get("BM_RenderPrimary/threads:2/normals:0/");
  const double prim2n = reporter.Get("BM_RenderPrimary/threads:2/normals:1/");
  const double f1 = reporter.Get("BM_RenderFrame/threads:1/packets:1/lights:1/");
  const double f2 = reporter.Get("BM_RenderFrame/threads:2/packets:1/lights:1/");
  const double f2s = reporter.Get("BM_RenderFrame/threads:2/packets:0/lights:1/");
  const double g1 = reporter.Get("BM_RenderFrame/threads:1/packets:1/lights:3/");
  const double g2 = reporter.Get("BM_RenderFrame/threads:2/packets:1/lights:3/");
  const double rays = 640.0 * 480.0;
  std::printf("\nTargets (medians of this run; times in ms):\n");
  std::printf("  raw rtcIntersect16, 2 threads:      %8.2f ms  %7.1f Mrays/s\n", raw2, rays / raw2 * 1e-3);
  std::printf("  renderer primary pass, 2 threads:   %8.2f ms  %7.1f Mrays/s\n", prim2, rays / prim2 * 1e-3);
  std::printf("  primary-ray throughput ratio:       %8.3f  (target >= 0.70)\n", raw2 / prim2);
  std::printf("  ... with normals:                   %8.2f ms  ratio %.3f\n", prim2n, raw2 / prim2n);
  std::printf("  640x480 4 spp key light, 2 threads: %8.2f ms  (target <= 40 ms)\n", f2);
  std::printf("  speed-up 2 vs 1 thread (key light): %8.3f  (target >= 1.8)\n", f1 / f2);
  std::printf("  speed-up 2 vs 1 thread (3 lights):  %8.3f\n", g1 / g2);
  std::printf("  packets vs single rays (key light): %8.3f  (single / packet time)\n", f2s / f2);
  return 0;
}
