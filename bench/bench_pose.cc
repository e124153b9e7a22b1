// Benchmarks of pipeline/pose (docs/pose.md, "Performance"). Target: PnP at most
// 50 us per object (16 points, ITERATIVE) on one thread. Inputs: 64 seeded random
// boxes (relative dims 0.3..3, 1.5..6 heights away) in the 600x800 Objectron
// frame, corners projected exactly then perturbed by 1 px Gaussian noise (the
// heatmap copies independently), cycled through so no result is cached.
// BM_OpenCvSolvePnpGeneric16/method:0 is the bare OpenCV call on the same points, in the
// same process (methods 1 = EPnP and 8 = SQPnP for comparison): the ratio BM_SolvePnp16 / it is cpsim's
// overhead (input checks, planarity test, keypoints, reprojection, RMS).
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>
// The bare-OpenCV baseline needs OpenCV's headers, which cpsim_pose keeps
// PRIVATE; it is compiled when the bench target sees them (bench/CMakeLists.txt
// DEPS opencv_calib3d opencv_core).
#if __has_include(<opencv2/calib3d.hpp>)
#include <opencv2/calib3d.hpp>
#define CPSIM_BENCH_OPENCV_BASELINE 1
#endif

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/random.h"
#include "pipeline/pose/lifting.h"
#include "pipeline/pose/pnp.h"
#include "pipeline/pose/scale.h"

namespace cpsim {
namespace {

struct Case {
  Vec3 rel;
  Box3 box;
  std::vector<Vec2> corners;  // 8, vertex order
  std::vector<Vec2> list16;   // interleaved [d0, h0, ...]
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = [] {
    std::vector<Case> out;
    const Intrinsics k = Intrinsics::ObjectronPortrait();
    for (std::uint64_t i = 0; out.size() < 64; ++i) {
      Rng rng(SeedFor(7, "bench_pose", {i}));
      Case c;
      c.rel = Vec3(std::exp(rng.Uniform(std::log(0.3), std::log(3.0))), 1.0,
                   std::exp(rng.Uniform(std::log(0.3), std::log(3.0))));
      const double z = rng.Uniform(1.5, 6.0);
      const Vec3 t = k.Unproject(Vec2(rng.Uniform(0.2, 0.8) * k.width, rng.Uniform(0.2, 0.8) * k.height)) * z;
      Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
      c.box = Box3{Rigid3(q.normalized(), t), c.rel};
      const Keypoints3 kps = c.box.Keypoints();
      bool front = true;
      for (const Vec3& p : kps) front = front && p.z() > 0.2;
      if (!front) continue;
      for (int j = 0; j < kNumVertices; ++j) {
        const Vec2 px = k.Project(kps[j + 1]);
        c.corners.push_back(px + Vec2(rng.Normal(), rng.Normal()));
        c.list16.push_back(c.corners.back());
        c.list16.push_back(px + Vec2(rng.Normal(), rng.Normal()));
      }
      out.push_back(c);
    }
    return out;
  }();
  return cases;
}

void BM_SolvePnp16(benchmark::State& state) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<int> v = ListVertexIndices(16);
  size_t i = 0;
  for (auto _ : state) {
    const Case& c = Cases()[i++ % Cases().size()];
    PoseResult r = SolvePnp(c.list16, v, c.rel, k);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SolvePnp16);

void BM_SolvePnp8(benchmark::State& state) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const std::vector<int> v = ListVertexIndices(8);
  size_t i = 0;
  for (auto _ : state) {
    const Case& c = Cases()[i++ % Cases().size()];
    PoseResult r = SolvePnp(c.corners, v, c.rel, k);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SolvePnp8);

#ifdef CPSIM_BENCH_OPENCV_BASELINE
// range(0): the OpenCV solver flag (SOLVEPNP_ITERATIVE, the reference's; EPNP and
// SQPNP for comparison only: cpsim does not use them for 6+ points).
void BM_OpenCvSolvePnpGeneric16(benchmark::State& state) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const cv::Matx33d km(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<std::vector<cv::Point3d>> obj;
  std::vector<std::vector<cv::Point2d>> img;
  for (const Case& c : Cases()) {
    const Keypoints3 model = CuboidKeypoints(c.rel);
    obj.emplace_back();
    img.emplace_back();
    for (int i = 0; i < 16; ++i) {
      const Vec3& x = model[i / 2 + 1];
      obj.back().emplace_back(x.x(), x.y(), x.z());
      img.back().emplace_back(c.list16[i].x(), c.list16[i].y());
    }
  }
  size_t i = 0;
  for (auto _ : state) {
    const size_t n = i++ % obj.size();
    std::vector<cv::Mat> rvecs;
    std::vector<cv::Mat> tvecs;
    const int count = cv::solvePnPGeneric(obj[n], img[n], km, cv::noArray(), rvecs, tvecs, false,
                                          static_cast<cv::SolvePnPMethod>(state.range(0)));
    benchmark::DoNotOptimize(count);
  }
  state.SetLabel(state.range(0) == cv::SOLVEPNP_ITERATIVE ? "iterative"
                 : state.range(0) == cv::SOLVEPNP_EPNP    ? "epnp"
                                                          : "sqpnp");
}
BENCHMARK(BM_OpenCvSolvePnpGeneric16)
    ->ArgName("method")
    ->Arg(cv::SOLVEPNP_ITERATIVE)
    ->Arg(cv::SOLVEPNP_EPNP)
    ->Arg(cv::SOLVEPNP_SQPNP);
#endif

void BM_SolvePnpFewPoints(benchmark::State& state) {
  // 4 or 5 points: arg 0 = reference EPnP, 1 = refined (EPnP + LM, AP3P candidates for 4).
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  PnpOptions opt;
  opt.few_points = state.range(1) == 0 ? FewPointsSolver::kReferenceEpnp : FewPointsSolver::kRefinedEpnp;
  const std::vector<int> v =
      state.range(0) == 4 ? std::vector<int>{0, 3, 5, 6} : std::vector<int>{0, 1, 2, 4, 7};
  size_t i = 0;
  for (auto _ : state) {
    const Case& c = Cases()[i++ % Cases().size()];
    std::vector<Vec2> pts;
    for (int j : v) pts.push_back(c.corners[j]);
    PoseResult r = SolvePnp(pts, v, c.rel, k, opt);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SolvePnpFewPoints)->Args({4, 0})->Args({4, 1})->Args({5, 0})->Args({5, 1});

void BM_Lifting(benchmark::State& state) {
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  const bool sixteen = state.range(0) == 16;
  const std::vector<int> v = ListVertexIndices(sixteen ? 16 : 8);
  size_t i = 0;
  for (auto _ : state) {
    const Case& c = Cases()[i++ % Cases().size()];
    LiftingResult r = LiftKeypoints(sixteen ? c.list16 : c.corners, v, k);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Lifting)->Arg(8)->Arg(16);

void BM_ScaleFromDepth(benchmark::State& state) {
  // Depth 600x800 (a constant wall; the estimator's cost is the pixel loop over
  // the projected box, independent of the values).
  const Intrinsics k = Intrinsics::ObjectronPortrait();
  std::vector<float> depth(static_cast<size_t>(k.width) * k.height, 3.0f);
  std::vector<PoseResult> poses;
  for (const Case& c : Cases()) poses.push_back(SolvePnp(c.list16, ListVertexIndices(16), c.rel, k));
  DepthScaleOptions opt;
  opt.min_inlier_fraction = 0.0;
  size_t i = 0;
  long long pixels = 0;
  for (auto _ : state) {
    ScaleResult r =
        ScaleFromDepth(poses[i++ % poses.size()], k, DepthImageView{k.width, k.height, depth.data()}, opt);
    pixels += r.support_pixels;
    benchmark::DoNotOptimize(r);
  }
  state.counters["support_px"] = benchmark::Counter(static_cast<double>(pixels) / state.iterations());
}
BENCHMARK(BM_ScaleFromDepth);

}  // namespace
}  // namespace cpsim

BENCHMARK_MAIN();
