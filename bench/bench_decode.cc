// Decoding benchmarks (docs/decoding.md "Performance"). Target: Disp.+Heatmap
// decoding of one 128x128 head set with K = 100 and up to 10 objects in at most
// 0.3 ms on one thread. Run:
//   build-heads/bench/bench_decode --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <cmath>
#include <numbers>

#include "pipeline/core/cuboid.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/npy_io.h"
#include "pipeline/heads/oracle.h"
#include "pipeline/heads/synthetic_network.h"

namespace cpsim {
namespace {

// Ten boxes on a 5 x 2 layout of a 640x480 image (CenterPose's 512 letterbox:
// 128x128 grid), every corner inside the image.
FrameAnnotation TenObjects() {
  FrameAnnotation f;
  f.scene = "bench";
  f.intrinsics.fx = f.intrinsics.fy = 600;
  f.intrinsics.cx = 319.5;
  f.intrinsics.cy = 239.5;
  f.intrinsics.width = 640;
  f.intrinsics.height = 480;
  const Eigen::Quaterniond up_flip = AxisAngle(Vec3::UnitX(), std::numbers::pi);
  for (int i = 0; i < 10; ++i) {
    ObjectAnnotation o;
    o.instance_id = i + 1;
    o.dims = Vec3(0.20 + 0.02 * i, 0.25, 0.18);
    o.cam_from_object = Rigid3(AxisAngle(Vec3::UnitX(), 0.4) * up_flip * AxisAngle(Vec3::UnitY(), 0.3 * i),
                               Vec3(-0.9 + 0.45 * (i % 5), i < 5 ? -0.3 : 0.35, 2.5));
    o.keypoints_3d = TransformKeypoints(o.cam_from_object, CuboidKeypoints(o.dims));
    o.keypoints_2d = ProjectKeypoints(f.intrinsics, o.keypoints_3d);
    for (auto& fl : o.keypoint_flags) fl.supported = true;
    o.visible_fraction = 1.0;
    f.objects.push_back(o);
  }
  return f;
}

Heads MakeHeads(const std::string& preset, const std::string& overrides) {
  SyntheticNetworkOptions o = SyntheticPreset(preset);
  ApplySyntheticOverrides(overrides, &o);
  return SyntheticNetwork(o).Run(TenObjects(), LetterboxTransform::CenterPose(640, 480));
}

void RunDecode(benchmark::State& state, const Heads& heads, Strategy strategy) {
  DecodeOptions o;
  o.strategy = strategy;
  Decoder decoder(o);
  DecodeResult result;
  decoder.Decode(heads, &result);  // warm the buffers
  for (auto _ : state) {
    decoder.Decode(heads, &result);
    benchmark::DoNotOptimize(result.detections.data());
  }
  state.counters["detections"] = static_cast<double>(result.detections.size());
}

// The target: 10 objects, typical network errors (background noise 0.05, a few
// false positives, missing corner peaks), Disp.+Heatmap.
void BM_DecodeDispHeatmap_10Objects_Typical(benchmark::State& state) {
  static const Heads heads = MakeHeads("typical", "miss_base=0,miss_small=0,fp_rate=0");
  RunDecode(state, heads, Strategy::kDispHeatmap);
}
BENCHMARK(BM_DecodeDispHeatmap_10Objects_Typical);

// 10 objects exactly (oracle heads).
void BM_DecodeDispHeatmap_10Objects_Oracle(benchmark::State& state) {
  static const Heads heads = MakeHeads("oracle", "");
  RunDecode(state, heads, Strategy::kDispHeatmap);
}
BENCHMARK(BM_DecodeDispHeatmap_10Objects_Oracle);

// Worst case for peak extraction: background noise up to 0.35 on every
// heatmap, so every vertex channel has far more than 100 valid peaks and the
// centre map has background peaks above the 0.3 keep threshold.
void BM_DecodeDispHeatmap_10Objects_HeavyNoise(benchmark::State& state) {
  static const Heads heads = MakeHeads("typical", "miss_base=0,miss_small=0,fp_rate=0,heatmap_noise=0.35");
  RunDecode(state, heads, Strategy::kDispHeatmap);
}
BENCHMARK(BM_DecodeDispHeatmap_10Objects_HeavyNoise);

void BM_DecodeDisplacement_10Objects_Typical(benchmark::State& state) {
  static const Heads heads = MakeHeads("typical", "miss_base=0,miss_small=0,fp_rate=0");
  RunDecode(state, heads, Strategy::kDisplacement);
}
BENCHMARK(BM_DecodeDisplacement_10Objects_Typical);

void BM_DecodeSampling_10Objects_Typical(benchmark::State& state) {
  static const Heads heads = MakeHeads("typical", "miss_base=0,miss_small=0,fp_rate=0");
  RunDecode(state, heads, Strategy::kSampling);
}
BENCHMARK(BM_DecodeSampling_10Objects_Typical);

// The reference fixture with background noise on every heatmap (numpy data).
void BM_DecodeDispHeatmap_FixtureTwoOverlapNoise(benchmark::State& state) {
  static const Heads heads =
      ReadHeadsNpy(std::string(CPSIM_TEST_DATA_DIR) + "/reference/decode/two_overlap_noise",
                   LetterboxTransform::CenterPose(512, 512));
  RunDecode(state, heads, Strategy::kDispHeatmap);
}
BENCHMARK(BM_DecodeDispHeatmap_FixtureTwoOverlapNoise);

// Component: 3x3 NMS + top-100 over the 8 vertex heatmaps alone.
void BM_VertexPeaks_Typical(benchmark::State& state) {
  static const Heads heads = MakeHeads("typical", "miss_base=0,miss_small=0,fp_rate=0");
  std::vector<Peak> peaks;
  for (auto _ : state) {
    for (int j = 0; j < 8; ++j) FindPeaks(heads.hm_hp, j, j, 0.1f, 100, &peaks);
    benchmark::DoNotOptimize(peaks.data());
  }
}
BENCHMARK(BM_VertexPeaks_Typical);

// For scale: producing the heads (not part of decoding).
void BM_SyntheticNetworkTypical_10Objects(benchmark::State& state) {
  const FrameAnnotation f = TenObjects();
  const SyntheticNetwork net(SyntheticPreset("typical"));
  const auto tr = LetterboxTransform::CenterPose(640, 480);
  for (auto _ : state) {
    Heads h = net.Run(f, tr);
    benchmark::DoNotOptimize(h.hm.data());
  }
}
BENCHMARK(BM_SyntheticNetworkTypical_10Objects);

}  // namespace
}  // namespace cpsim

BENCHMARK_MAIN();
