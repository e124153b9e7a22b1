// pipeline/eval benchmarks (docs/evaluation.md, "Speed").
//
//   build-eval/bench/bench_eval --benchmark_min_time=1
//
// Data mode (no benchmark runs; used by tools/bench for the end-to-end `cpsim
// eval` time and peak-RSS figures):
//   bench_eval --write-synthetic-eval DIR FRAMES
// writes DIR/data (a cpsim dataset: manifest.json + FRAMES annotation JSON files)
// and DIR/pred (meta.json + predictions.jsonl) from MakeSyntheticEval(FRAMES, 3),
// the same frames BM_EvaluateStored10kFrames evaluates; `cpsim eval --data DIR/data
// --pred DIR/pred --out R` then evaluates them.
//
// Targets (brief): 3D IoU >= 300,000 box pairs/s per core; symmetric IoU with 100
// rotations >= 3,000 pairs/s; 10,000 frames of stored predictions < 30 s.
// BM_Iou3dQhull is the reference algorithm (Objectron's kept points + Qhull), the
// baseline the closed form is compared with in the same process.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/random.h"
#include "pipeline/eval/evaluate_stored.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/iou3d.h"
#include "tests/eval/eval_test_util.h"

namespace cpsim {
namespace {

Eigen::Quaterniond RandomRotation(Rng& rng) {
  return Eigen::Quaterniond(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal()).normalized();
}

// Overlapping pairs in random poses: centres within 0.2 of each other, sizes 0.2..1.
std::vector<std::pair<Box3, Box3>> MakePairs(int n) {
  std::vector<std::pair<Box3, Box3>> pairs;
  Rng rng(SeedFor(1, "bench-eval-pairs"));
  auto box = [&]() {
    Box3 b;
    b.dims = Vec3(rng.Uniform(0.2, 1.0), rng.Uniform(0.2, 1.0), rng.Uniform(0.2, 1.0));
    b.target_from_box = Rigid3(RandomRotation(rng),
                               Vec3(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1), rng.Uniform(2.0, 2.2)));
    return b;
  };
  for (int i = 0; i < n; ++i) {
    Box3 a = box();
    Box3 b = box();
    pairs.emplace_back(a, b);
  }
  return pairs;
}

const std::vector<std::pair<Box3, Box3>>& Pairs() {
  static const auto pairs = MakePairs(4096);
  return pairs;
}

void BM_Iou3dClosedForm(benchmark::State& state) {
  const auto& pairs = Pairs();
  size_t i = 0;
  double sum = 0.0;
  for (auto _ : state) {
    const auto& p = pairs[i++ & 4095];
    sum += Iou3d(p.first, p.second).iou;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
  state.counters["mean_iou"] = sum / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Iou3dClosedForm);

void BM_Iou3dKeypoints(benchmark::State& state) {
  // Boxes given as 9 keypoints: includes the two FitBox calls.
  std::vector<std::pair<Keypoints3, Keypoints3>> kps;
  for (const auto& p : Pairs()) kps.emplace_back(p.first.Keypoints(), p.second.Keypoints());
  size_t i = 0;
  double sum = 0.0;
  for (auto _ : state) {
    const auto& p = kps[i++ & 4095];
    sum += Iou3dKeypoints(p.first, p.second).iou;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Iou3dKeypoints);

void BM_Iou3dQhull(benchmark::State& state) {
  const auto& pairs = Pairs();
  Iou3dOptions o;
  o.method = IouVolumeMethod::kQhull;
  size_t i = 0;
  double sum = 0.0;
  for (auto _ : state) {
    const auto& p = pairs[i++ & 4095];
    sum += Iou3d(p.first, p.second, o).iou;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Iou3dQhull);

void BM_SymmetricIou100(benchmark::State& state) {
  const auto& pairs = Pairs();
  size_t i = 0;
  double sum = 0.0;
  for (auto _ : state) {
    const auto& p = pairs[i++ & 4095];
    sum += SymmetricIou3d(p.first, p.second, 100).best.iou;
  }
  benchmark::DoNotOptimize(sum);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SymmetricIou100);

// The evaluator on 10,000 synthetic frames in memory (1-3 objects each, 2 of the
// 5 categories symmetric with 100 rotations; pose failures, duplicates, false
// positives), default centerpose protocol, single thread: AddFrame x 10,000 + Finish.
void BM_Evaluator10kFrames(benchmark::State& state) {
  static const testing::SyntheticEval data = testing::MakeSyntheticEval(10000, 3);
  long long predictions = 0;
  for (auto _ : state) {
    Evaluator ev;
    for (size_t f = 0; f < data.gt.size(); ++f) ev.AddFrame(data.gt[f], data.pred[f]);
    const EvalReport r = ev.Finish();
    predictions = r.mean.predictions.evaluated;
    benchmark::DoNotOptimize(r.mean.metrics[0].mean);
  }
  state.counters["frames"] = static_cast<double>(data.gt.size());
  state.counters["evaluated_predictions"] = static_cast<double>(predictions);
  state.SetItemsProcessed(state.iterations() * static_cast<long long>(data.gt.size()));
}
BENCHMARK(BM_Evaluator10kFrames)->Unit(benchmark::kSecond)->Iterations(2);

// The same 10,000 frames stored on disk (10,000 annotation JSON files and one
// predictions.jsonl, written once before timing): reading, pairing and evaluating,
// what `cpsim eval` does. Target: < 30 s.
void BM_EvaluateStored10kFrames(benchmark::State& state) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "cpsim_bench_eval";
  static const bool written = [&] {
    std::filesystem::remove_all(dir);
    testing::WriteSyntheticEval(testing::MakeSyntheticEval(10000, 3), dir / "data", dir / "pred");
    return true;
  }();
  benchmark::DoNotOptimize(written);
  for (auto _ : state) {
    const EvalReport r = EvaluateStoredPredictions(dir / "data", dir / "pred", EvalOptions());
    benchmark::DoNotOptimize(r.mean.metrics[0].mean);
  }
  state.SetItemsProcessed(state.iterations() * 10000);
}
BENCHMARK(BM_EvaluateStored10kFrames)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace cpsim

int main(int argc, char** argv) {
  if (argc >= 2 && std::strcmp(argv[1], "--write-synthetic-eval") == 0) {
    if (argc != 4) {
      std::fprintf(stderr, "usage: bench_eval --write-synthetic-eval DIR FRAMES\n");
      return 2;
    }
    const long frames = std::strtol(argv[3], nullptr, 10);
    if (frames < 1 || frames > 1000000) {
      std::fprintf(stderr, "bench_eval: FRAMES must be in [1, 1000000], got '%s'\n", argv[3]);
      return 2;
    }
    const std::filesystem::path dir = argv[2];
    std::filesystem::remove_all(dir / "data");
    std::filesystem::remove_all(dir / "pred");
    cpsim::testing::WriteSyntheticEval(cpsim::testing::MakeSyntheticEval(static_cast<int>(frames), 3),
                                       dir / "data", dir / "pred");
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
