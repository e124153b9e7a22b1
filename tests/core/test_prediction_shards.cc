// Prediction shards merge into the single-machine prediction folder, byte for
// byte, and every inconsistent set of shards is refused with no output
// (pipeline/core/prediction_shards.h).
#include "pipeline/core/prediction_shards.h"

#include <gtest/gtest.h>

#include <fstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/prediction.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

namespace fs = std::filesystem;

// T frames over two datasets ("mug" 0..4, "cup" 0..T-6), frame n with n % 3 detections.
std::vector<FramePrediction> Frames(int total) {
  std::vector<FramePrediction> out;
  for (int n = 0; n < total; ++n) {
    FramePrediction f;
    f.dataset = n < 5 ? "mug" : "cup";
    f.frame_index = n < 5 ? n : n - 5;
    for (int d = 0; d < n % 3; ++d) {
      PredictedObject p;
      p.category = f.dataset;
      p.score = 0.25 + 0.1 * d + 0.01 * n;
      p.ct = Vec2(10.5 + n, 20.125 * d);
      f.objects.push_back(p);
    }
    out.push_back(f);
  }
  return out;
}

PredictionMeta Meta() {
  PredictionMeta m;
  m.info["heads"] = "synthetic:typical";
  m.info["keep_threshold"] = 0.3;
  m.info["data"] = "data/suite";
  return m;
}

// What `cpsim infer --shard I/N` writes: the jobs n % N == I, meta.info.shard last.
void WriteShards(const fs::path& base, const std::vector<FramePrediction>& all, int count) {
  for (int i = 0; i < count; ++i) {
    std::vector<FramePrediction> mine;
    for (size_t n = 0; n < all.size(); ++n) {
      if (Shard{i, count}.Owns(static_cast<long long>(n))) mine.push_back(all[n]);
    }
    PredictionMeta m = Meta();
    m.info["shard"] = PredictionShardJson(Shard{i, count}, static_cast<long long>(all.size()));
    WritePredictions(base / ("p" + std::to_string(i)), m, mine);
  }
}

std::vector<fs::path> Dirs(const fs::path& base, std::vector<int> order) {
  std::vector<fs::path> out;
  for (int i : order) out.push_back(base / ("p" + std::to_string(i)));
  return out;
}

std::string MergeError(const std::vector<fs::path>& shards, const fs::path& out) {
  try {
    MergePredictionShards(shards, out, false);
  } catch (const InputError& e) {
    EXPECT_FALSE(fs::exists(out)) << "partial output left in " << out;
    return e.what();
  }
  return "";
}

TEST(PredictionShards, MergeEqualsTheSingleMachineFolderForAnyShardCount) {
  const fs::path dir = testing::TestTempDir();
  for (int total : {0, 1, 7, 12}) {
    const std::vector<FramePrediction> all = Frames(total);
    const fs::path one = dir / ("one" + std::to_string(total));
    WritePredictions(one, Meta(), all);
    for (int count : {2, 3, 5, 13}) {
      const fs::path base = dir / ("t" + std::to_string(total) + "n" + std::to_string(count));
      WriteShards(base, all, count);
      std::vector<int> order;
      for (int i = count - 1; i >= 0; --i) order.push_back(i);  // any order
      MergePredictionShards(Dirs(base, order), base / "merged", false);
      EXPECT_EQ(ReadFileBytes(base / "merged" / "predictions.jsonl"),
                ReadFileBytes(one / "predictions.jsonl"))
          << total << " frames, " << count << " shards";
      EXPECT_EQ(ReadFileBytes(base / "merged" / "meta.json"), ReadFileBytes(one / "meta.json"));
      EXPECT_FALSE(IsPredictionFolder(base / "nonexistent"));
      EXPECT_TRUE(IsPredictionFolder(base / "merged"));
    }
  }
  // 7 frames in 3 shards: 3, 2, 2 lines.
  const fs::path base = dir / "t7n3";
  EXPECT_EQ(ReadPredictions(base / "p0").size(), 3u);
  EXPECT_EQ(ReadPredictions(base / "p2").size(), 2u);
}

TEST(PredictionShards, MissingDuplicateOrForeignShardsAreRefused) {
  const fs::path dir = testing::TestTempDir();
  const std::vector<FramePrediction> all = Frames(9);
  WriteShards(dir, all, 3);
  std::string e = MergeError(Dirs(dir, {0, 2}), dir / "out");
  EXPECT_NE(e.find("shard 1/3 is missing"), std::string::npos) << e;
  e = MergeError(Dirs(dir, {0, 1, 2, 1}), dir / "out");
  EXPECT_NE(e.find("info.shard.index"), std::string::npos) << e;
  // A shard of another split of the same job.
  WriteShards(dir / "other", all, 2);
  e = MergeError({dir / "p0", dir / "p1", dir / "other" / "p1"}, dir / "out");
  EXPECT_NE(e.find("info.shard.count"), std::string::npos) << e;
  // A shard of another inference (other options).
  PredictionMeta m = Meta();
  m.info["keep_threshold"] = 0.5;
  m.info["shard"] = PredictionShardJson(Shard{2, 3}, 9);
  WritePredictions(dir / "q2", m, {all[2], all[5], all[8]});
  e = MergeError({dir / "p0", dir / "p1", dir / "q2"}, dir / "out");
  EXPECT_NE(e.find("apart from info.shard"), std::string::npos) << e;
  EXPECT_NE(e.find("q2"), std::string::npos) << e;
  // A single-machine folder is not a shard.
  WritePredictions(dir / "single", Meta(), all);
  e = MergeError({dir / "single"}, dir / "out");
  EXPECT_NE(e.find("info.shard"), std::string::npos) << e;
  EXPECT_NE(e.find("single"), std::string::npos) << e;
}

TEST(PredictionShards, ShortOrLongShardFilesAreNamedWithTheLine) {
  const fs::path dir = testing::TestTempDir();
  const std::vector<FramePrediction> all = Frames(8);
  WriteShards(dir, all, 3);  // 3, 3, 2 lines
  const std::string p1 = ReadFileBytes(dir / "p1" / "predictions.jsonl");
  // One line short (a shard written by another --data).
  std::ofstream(dir / "p1" / "predictions.jsonl", std::ios::binary) << p1.substr(0, p1.find('\n') + 1);
  std::string e = MergeError(Dirs(dir, {0, 1, 2}), dir / "out");
  EXPECT_NE(e.find("p1/predictions.jsonl:line 2"), std::string::npos) << e;
  EXPECT_NE(e.find("holds 3 lines"), std::string::npos) << e;
  // One line too many.
  std::ofstream(dir / "p1" / "predictions.jsonl", std::ios::binary) << p1 << p1.substr(0, p1.find('\n') + 1);
  e = MergeError(Dirs(dir, {0, 1, 2}), dir / "out");
  EXPECT_NE(e.find("p1/predictions.jsonl:line 4"), std::string::npos) << e;
  EXPECT_NE(e.find("the end of the file"), std::string::npos) << e;
  // A previous merge is replaced only with force.
  std::ofstream(dir / "p1" / "predictions.jsonl", std::ios::binary) << p1;
  MergePredictionShards(Dirs(dir, {0, 1, 2}), dir / "again", false);
  EXPECT_THROW(MergePredictionShards(Dirs(dir, {0, 1, 2}), dir / "again", false), InputError);
  MergePredictionShards(Dirs(dir, {2, 1, 0}), dir / "again", true);
  EXPECT_EQ(ReadPredictions(dir / "again").size(), 8u);
}

}  // namespace
}  // namespace cpsim
