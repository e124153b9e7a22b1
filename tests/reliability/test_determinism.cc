// Determinism through the real binary (docs/reliability.md, item 3): the same
// command gives byte-identical outputs across runs and thread counts, for
// render (and its shard/merge and resume paths), infer with every head source
// (the seeded ones included: synthetic presets, the Sampling strategy), eval
// and run. Each command runs in its own folder with the same relative
// arguments, so paths written into outputs are equal too; folders are compared
// file by file (size and 64-bit FNV-1a digest).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/reliability/fixture.h"

namespace cpsim::reliability {
namespace {

fs::path Base(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "cpsim_tests" /
                     ("reliability_determinism." + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Runs `args` (+ "--threads T") in fresh folders `base/t<T>` (after `prepare`)
// for each T, and expects `out` to be byte-identical across all of them.
void ExpectSameAcrossThreads(const fs::path& base, const std::vector<std::string>& args,
                             const std::string& out, const std::function<void(const fs::path&)>& prepare,
                             std::vector<int> threads = {1, 2, 0, 2}) {
  TreeDigest first;
  std::string first_name;
  for (size_t k = 0; k < threads.size(); ++k) {
    const fs::path dir = base / ("run" + std::to_string(k) + "_t" + std::to_string(threads[k]));
    fs::create_directories(dir);
    prepare(dir);
    std::vector<std::string> a = args;
    a.push_back("--threads");
    a.push_back(std::to_string(threads[k]));
    ASSERT_TRUE(RunOk(a, dir));
    const TreeDigest d = DigestTree(dir / out);
    ASSERT_FALSE(d.empty()) << "no output in " << (dir / out);
    if (k == 0) {
      first = d;
      first_name = dir.filename().string();
    } else {
      EXPECT_EQ(DiffTrees(first, d, first_name, dir.filename().string()), "")
          << "outputs differ (threads " << threads[0] << " vs " << threads[k] << ")";
    }
  }
}

void CopyFixture(const fs::path& dir) {
  const Fixture& fx = GetFixture();
  fs::copy_file(fx.scene(), dir / "tiny.yaml", fs::copy_options::overwrite_existing);
  CopyTree(fx.ds(), dir / "ds");
  CopyTree(fx.heads(), dir / "heads");
}

TEST(Determinism, RenderAcrossThreadCountsAndRuns) {
  ExpectSameAcrossThreads(Base("render"),
                          {"render", "--scene", "tiny.yaml", "--frames", "4", "--out", "out", "--progress",
                           "none", "--format", "centerpose"},
                          "out", CopyFixture);
}

TEST(Determinism, RenderShardsMergeAndResumeEqualOneRun) {
  const fs::path base = Base("shards");
  CopyFixture(base);
  const std::vector<std::string> render = {"render", "--scene",    "tiny.yaml", "--frames",
                                           "5",      "--progress", "none"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = render;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_TRUE(RunOk(with({"--out", "single"}), base));
  const TreeDigest single = DigestTree(base / "single");
  // Shards filling one folder.
  ASSERT_TRUE(RunOk(with({"--out", "shared", "--shard", "1/2", "--threads", "1"}), base));
  ASSERT_TRUE(RunOk(with({"--out", "shared", "--shard", "0/2", "--threads", "2"}), base));
  EXPECT_EQ(DiffTrees(single, DigestTree(base / "shared"), "single", "shared"), "");
  // One folder per shard, then merge.
  ASSERT_TRUE(RunOk(with({"--out", "s0", "--shard", "0/3"}), base));
  ASSERT_TRUE(RunOk(with({"--out", "s1", "--shard", "1/3"}), base));
  ASSERT_TRUE(RunOk(with({"--out", "s2", "--shard", "2/3"}), base));
  ASSERT_TRUE(RunOk({"merge", "s2", "s0", "s1", "--out", "merged"}, base));
  EXPECT_EQ(DiffTrees(single, DigestTree(base / "merged"), "single", "merged"), "");
  // Resume after frames went missing.
  CopyTree(base / "single", base / "resumed");
  fs::remove(base / "resumed/frames/000001.json");
  fs::remove(base / "resumed/frames/000003.json");
  fs::remove(base / "resumed/frames/000003.png");
  ASSERT_TRUE(RunOk(with({"--out", "resumed", "--resume"}), base));
  EXPECT_EQ(DiffTrees(single, DigestTree(base / "resumed"), "single", "resumed"), "");
}

// Every head source, with its seeded randomness where it has some.
TEST(Determinism, InferEveryHeadSourceAcrossThreadCounts) {
  const std::string probe = std::string(CPSIM_SOURCE_DIR) + "/tests/data/onnx/letterbox_probe.onnx";
  struct Source {
    std::string name;
    std::vector<std::string> args;
  };
  const std::vector<Source> sources = {
      {"oracle", {"--heads", "oracle"}},
      {"oracle_sampling", {"--heads", "oracle", "--strategy", "sampling", "--seed", "5"}},
      {"synthetic_typical", {"--heads", "synthetic:typical", "--seed", "11"}},
      {"synthetic_hard_sampling", {"--heads", "synthetic:hard", "--strategy", "sampling", "--seed", "12"}},
      {"synthetic_override_distance",
       {"--heads", "synthetic", "--synthetic", "disp_sigma=0.08", "--strategy", "distance"}},
      {"npy", {"--heads", "npy:heads", "--strategy", "heatmap"}},
      {"onnx", {"--heads", "onnx:" + probe, "--input-size", "512", "--dims", "lifting"}},
  };
  for (const Source& s : sources) {
    SCOPED_TRACE(s.name);
    std::vector<std::string> args = {"infer", "--data", "ds", "--out", "out", "--dump-heads", "out/heads"};
    args.insert(args.end(), s.args.begin(), s.args.end());
    ExpectSameAcrossThreads(Base("infer_" + s.name), args, "out", CopyFixture);
  }
}

TEST(Determinism, EvalEveryProtocolTwice) {
  for (const char* protocol : {"centerpose", "objectron", "strict"}) {
    SCOPED_TRACE(protocol);
    const fs::path base = Base(std::string("eval_") + protocol);
    TreeDigest first;
    for (int k = 0; k < 2; ++k) {
      const fs::path dir = base / ("run" + std::to_string(k));
      fs::create_directories(dir);
      CopyFixture(dir);
      ASSERT_TRUE(
          RunOk({"infer", "--data", "ds", "--heads", "synthetic:hard", "--seed", "3", "--out", "pred"}, dir));
      ASSERT_TRUE(
          RunOk({"eval", "--data", "ds", "--pred", "pred", "--out", "out", "--protocol", protocol}, dir));
      const TreeDigest d = DigestTree(dir / "out");
      ASSERT_EQ(d.size(), 5u);  // report.md, .json, .csv, records.jsonl, the output marker
      if (k == 0) {
        first = d;
      } else {
        EXPECT_EQ(DiffTrees(first, d, "run0", "run1"), "");
      }
    }
  }
}

TEST(Determinism, RunAcrossThreadCounts) {
  ExpectSameAcrossThreads(
      Base("run"),
      {"run", "--out", "out", "--categories", "mug,bottle", "--frames", "2", "--progress", "none"}, "out",
      [](const fs::path&) {}, {1, 2});
}

}  // namespace
}  // namespace cpsim::reliability
