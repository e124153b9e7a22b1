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
//   BM_BuildScene                   RenderScene construction (tessellation + BVHs);
//   BM_CategoryFrame/category:C/threads:T  scene construction + Render() of frames of the
//                                   built-in category scenes (600 x 800, 4 spp: what
//                                   `cpsim run` renders), C = -1 for all ten in turn;
//   BM_RawEmbreeFrame/threads:T     the Embree work of a 4 spp key-light frame alone
//                                   (centre, camera and shadow rays; no shading);
//   BM_RawEmbreeStream/threads:T    the raw loop as coherent rtcIntersectNp streams
//                                   (256 rays per tile), to compare with the packets.
// After the runs the program prints the ratios the targets are stated in, each
// from medians measured in this same process. tools/bench runs the issue-6
// subset (docs/performance.md).
//
//   bench_render --checksum
// prints a digest of every output buffer of the demo scene and of frames 0, 1
// of each category scene, rendered with 1 and 2 threads, and fails if the two
// differ: a performance change must leave these digests unchanged.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include "bench/median_reporter.h"
#include "bench/raw_rays.h"
#include "pipeline/core/parallel.h"
#include "sim/render/demo_scene.h"
#include "sim/render/renderer.h"
#include "sim/scene/categories.h"
#include "sim/scene/sampler.h"
#include "sim/scene/scene_spec.h"

namespace {

using cpsim::bench::PinholeRays;
using cpsim::bench::RawFramePass;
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
  const PinholeRays camera(s);
  RTCScene scene = rs.EmbreeTopLevelScene();
  std::vector<double> sums(static_cast<size_t>(tiles_x) * tiles_y, 0.0);
  cpsim::ParallelFor(tiles_x * tiles_y, threads, [&](long long t) {
    const int tx0 = static_cast<int>(t % tiles_x) * 16, ty0 = static_cast<int>(t / tiles_x) * 16;
    double sum = 0.0;
    for (int by = ty0; by < std::min(h, ty0 + 16); by += 4) {
      for (int bx = tx0; bx < std::min(w, tx0 + 16); bx += 4) {
        alignas(64) int valid[16];
        alignas(64) RTCRayHit16 rh;
        camera.Fill(bx, by, 0.0f, 0.0f, valid, rh);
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

// The same rays as RawPacketPass, traced as one coherent SOA stream per 16x16
// tile (rtcIntersectNp, 256 rays in 4x4-block order): Embree's stream traversal.
double RawStreamPass(const RenderScene& rs, int threads) {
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
    constexpr int kN = 256;
    alignas(64) float ox[kN], oy[kN], oz[kN], dx[kN], dy[kN], dz[kN], tn[kN], tf[kN], tm[kN];
    alignas(64) float ngx[kN], ngy[kN], ngz[kN], hu[kN], hv[kN];
    alignas(64) unsigned mask[kN], id[kN], flags[kN], prim[kN], geom[kN], inst[kN];
    const int tx0 = static_cast<int>(t % tiles_x) * 16, ty0 = static_cast<int>(t / tiles_x) * 16;
    int n = 0;
    for (int by = ty0; by < std::min(h, ty0 + 16); by += 4) {
      for (int bx = tx0; bx < std::min(w, tx0 + 16); bx += 4) {
        for (int l = 0; l < 16; ++l) {
          const int px = bx + (l & 3), py = by + (l >> 2);
          if (px >= w || py >= h) continue;
          const float x = (static_cast<float>(px) - cx) / fx, y = (static_cast<float>(py) - cy) / fy;
          const Eigen::Vector3f d = r.col(0) * x + r.col(1) * y + r.col(2);
          ox[n] = o.x();
          oy[n] = o.y();
          oz[n] = o.z();
          dx[n] = d.x();
          dy[n] = d.y();
          dz[n] = d.z();
          tn[n] = 0.0f;
          tf[n] = INFINITY;
          tm[n] = 0.0f;
          mask[n] = 0xFFFFFFFFu;
          id[n] = static_cast<unsigned>(n);
          flags[n] = 0;
          geom[n] = RTC_INVALID_GEOMETRY_ID;
          inst[n] = RTC_INVALID_GEOMETRY_ID;
          ++n;
        }
      }
    }
    RTCRayHitNp rh;
    rh.ray = RTCRayNp{ox, oy, oz, tn, dx, dy, dz, tm, tf, mask, id, flags};
    rh.hit.Ng_x = ngx;
    rh.hit.Ng_y = ngy;
    rh.hit.Ng_z = ngz;
    rh.hit.u = hu;
    rh.hit.v = hv;
    rh.hit.primID = prim;
    rh.hit.geomID = geom;
    rh.hit.instID[0] = inst;
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersectNp(scene, &ctx, &rh, static_cast<unsigned>(n));
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      if (geom[i] != RTC_INVALID_GEOMETRY_ID) sum += tf[i];
    }
    sums[t] = sum;
  });
  double total = 0.0;
  for (double v : sums) total += v;
  return total;
}

// One raw pass per iteration; Mrays/s of the 640x480 primary rays.
void RunRawPass(benchmark::State& state, double (*pass)(const RenderScene&, int)) {
  const int threads = static_cast<int>(state.range(0));
  const RenderScene rs(KeyLightScene());
  for (auto _ : state) benchmark::DoNotOptimize(pass(rs, threads));
  state.counters["Mrays/s"] =
      benchmark::Counter(640.0 * 480.0 * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
// Short (4-8 ms) passes: run each repetition for at least 1 s so that the
// medians are stable on a shared machine.
void RawPassArgs(benchmark::internal::Benchmark* b) {
  b->Arg(1)->Arg(2)->ArgName("threads")->MinTime(1.0)->UseRealTime()->Unit(benchmark::kMillisecond);
}
void BM_RawEmbreeStream(benchmark::State& state) { RunRawPass(state, RawStreamPass); }
BENCHMARK(BM_RawEmbreeStream)->Apply(RawPassArgs);
void BM_RawEmbreePacket16(benchmark::State& state) { RunRawPass(state, RawPacketPass); }
BENCHMARK(BM_RawEmbreePacket16)->Apply(RawPassArgs);

void BM_RawEmbreeFrame(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const RenderScene rs(KeyLightScene());
  long long rays = 0;
  for (auto _ : state) benchmark::DoNotOptimize(RawFramePass(rs, threads, &rays));
  state.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RawEmbreeFrame)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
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

// Frames of the built-in category scenes, what `cpsim run` renders (600 x 800,
// 4 spp, 1-3 lights of the three types, uniform or map environment, textures):
// frames 0..7 of each scene (seed 0), scene construction + Render() per frame.
// range(0): index into CategoryNames(), -1 = all ten in turn; range(1): threads.
void BM_CategoryFrame(benchmark::State& state) {
  const std::vector<std::string>& names = cpsim::sim::CategoryNames();
  std::vector<SceneInstance> frames;
  for (size_t c = 0; c < names.size(); ++c) {
    if (state.range(0) >= 0 && static_cast<size_t>(state.range(0)) != c) continue;
    const cpsim::sim::SceneSpec spec = cpsim::sim::BuiltinScene(names[c]);
    for (int i = 0; i < (state.range(0) >= 0 ? 8 : 2); ++i)
      frames.push_back(cpsim::sim::SampleFrame(spec, 0, i));
  }
  RenderOptions options;
  options.threads = static_cast<int>(state.range(1));
  size_t next = 0;
  for (auto _ : state) {
    const RenderScene rs(frames[next++ % frames.size()], options);
    const cpsim::sim::RenderedFrame f = rs.Render();
    benchmark::DoNotOptimize(f.rgb.data());
  }
  state.SetLabel(state.range(0) >= 0 ? names[state.range(0)] : "all");
}
BENCHMARK(BM_CategoryFrame)
    ->ArgNames({"category", "threads"})
    ->Args({-1, 1})
    ->Args({-1, 2})
    ->ArgsProduct({benchmark::CreateDenseRange(0, 9, 1), {1}})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

// --checksum: prints a 64-bit FNV-1a digest of every output buffer (rgb, depth,
// ids, normals, visible counts) of the demo scene (key light; three lights with
// normals) and of frames 0 and 1 of every category scene, each rendered with 1
// and 2 threads (the digests must agree), and returns 1 if they do not. Used to
// check that a performance change leaves the images byte-identical.
std::uint64_t Fnv(const void* data, size_t bytes, std::uint64_t h) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 0x100000001b3ULL;
  return h;
}

std::uint64_t Digest(const cpsim::sim::RenderedFrame& f) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  h = Fnv(f.rgb.data(), f.rgb.size(), h);
  h = Fnv(f.depth.data(), f.depth.size() * sizeof(float), h);
  h = Fnv(f.instance_id.data(), f.instance_id.size() * sizeof(std::uint32_t), h);
  h = Fnv(f.normals.data(), f.normals.size() * sizeof(float), h);
  h = Fnv(f.visible_pixels.data(), f.visible_pixels.size() * sizeof(long long), h);
  return h;
}

int Checksums() {
  std::vector<std::pair<std::string, SceneInstance>> scenes;
  scenes.emplace_back("demo_key", KeyLightScene());
  SceneInstance three = DemoScene(640, 480);
  three.settings.write_normals = true;
  scenes.emplace_back("demo_3lights_normals", three);
  for (const std::string& name : cpsim::sim::CategoryNames()) {
    const cpsim::sim::SceneSpec spec = cpsim::sim::BuiltinScene(name);
    for (int i = 0; i < 2; ++i)
      scenes.emplace_back(name + "_" + std::to_string(i), cpsim::sim::SampleFrame(spec, 0, i));
  }
  int bad = 0;
  for (const auto& [name, scene] : scenes) {
    std::uint64_t d[2];
    for (int t = 1; t <= 2; ++t) {
      RenderOptions o;
      o.threads = t;
      d[t - 1] = Digest(RenderScene(scene, o).Render());
    }
    std::printf("%-24s %016llx%s\n", name.c_str(), static_cast<unsigned long long>(d[0]),
                d[0] == d[1] ? "" : "  DIFFERS WITH 2 THREADS");
    bad += d[0] != d[1];
  }
  return bad ? 1 : 0;
}

int main(int argc, char** argv) {
  if (argc == 2 && std::string(argv[1]) == "--checksum") return Checksums();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  cpsim::bench::MedianReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  const double raw2 = reporter.Ms("BM_RawEmbreePacket16/threads:2/");
  const double prim2 = reporter.Ms("BM_RenderPrimary/threads:2/normals:0/");
  const double prim2n = reporter.Ms("BM_RenderPrimary/threads:2/normals:1/");
  const double f1 = reporter.Ms("BM_RenderFrame/threads:1/packets:1/lights:1/");
  const double f2 = reporter.Ms("BM_RenderFrame/threads:2/packets:1/lights:1/");
  const double f2s = reporter.Ms("BM_RenderFrame/threads:2/packets:0/lights:1/");
  const double g1 = reporter.Ms("BM_RenderFrame/threads:1/packets:1/lights:3/");
  const double g2 = reporter.Ms("BM_RenderFrame/threads:2/packets:1/lights:3/");
  const double rays = 640.0 * 480.0;
  std::printf("\nTargets (medians of this run; times in ms):\n");
  std::printf("  raw rtcIntersect16, 2 threads:      %8.2f ms  %7.1f Mrays/s\n", raw2, rays / raw2 * 1e-3);
  std::printf("  renderer primary pass, 2 threads:   %8.2f ms  %7.1f Mrays/s\n", prim2, rays / prim2 * 1e-3);
  std::printf("  primary-ray throughput ratio:       %8.3f  (target >= 0.70)\n", raw2 / prim2);
  std::printf("  ... with normals:                   %8.2f ms  ratio %.3f\n", prim2n, raw2 / prim2n);
  std::printf(
      "  640x480 4 spp key light, 2 threads: %8.2f ms  (Render() alone; the 40 ms target adds ground "
      "truth and files: bench_dataset)\n",
      f2);
  std::printf("  speed-up 2 vs 1 thread (key light): %8.3f  (target >= 1.8)\n", f1 / f2);
  std::printf("  speed-up 2 vs 1 thread (3 lights):  %8.3f\n", g1 / g2);
  std::printf("  packets vs single rays (key light): %8.3f  (single / packet time)\n", f2s / f2);
  return 0;
}
