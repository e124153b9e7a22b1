#include "pipeline/core/prediction_shards.h"

#include <fstream>
#include <map>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/prediction.h"

namespace fs = std::filesystem;

namespace cpsim {

long long CountFrames(const std::vector<DatasetIndex>& datasets) {
  long long n = 0;
  for (const auto& ds : datasets) n += static_cast<long long>(ds.frames.size());
  return n;
}

OrderedJson PredictionShardJson(const Shard& shard, long long total_frames) {
  OrderedJson j;
  j["index"] = shard.index;
  j["count"] = shard.count;
  j["frames"] = total_frames;
  return j;
}

bool IsPredictionFolder(const fs::path& dir) {
  std::error_code ec;
  return fs::exists(dir / "meta.json", ec) && !fs::exists(dir / "manifest.json", ec);
}

namespace {

struct ShardFolder {
  fs::path dir;
  Shard shard;
  long long frames = 0;
  std::string meta_text;  // meta.json without info.shard: the single-machine meta.json
};

ShardFolder ReadShardMeta(const fs::path& dir) {
  ReadPredictionMeta(dir);  // validates format and version
  const fs::path file = dir / "meta.json";
  const JsonPath at = JsonPath(file.string()) / "info" / "shard";
  // Parsed again keeping the key order, so that the merged meta.json is the one
  // a single machine writes.
  OrderedJson meta = OrderedJson::parse(ReadFileBytes(file));
  OrderedJson& info = meta["info"];
  if (!info.contains("shard")) at.Fail("a prediction shard (made by 'cpsim infer --shard I/N' with N > 1)");
  const Json s = Json::parse(info["shard"].dump());
  if (!s.is_object()) at.Fail("an object {index, count, frames}");
  CheckKeys(s, {"index", "count", "frames"}, at);
  ShardFolder f;
  f.dir = dir;
  f.shard.count = static_cast<int>(GetInt(Member(s, "count", at), at / "count", 2, kMaxShards));
  f.shard.index = static_cast<int>(GetInt(Member(s, "index", at), at / "index", 0, f.shard.count - 1));
  f.frames = GetInt(Member(s, "frames", at), at / "frames", 0, 1LL << 40);
  info.erase("shard");
  f.meta_text = DumpJson(meta);
  return f;
}

// Shard I of N of T jobs holds ceil((T - I) / N) lines.
long long ShardLines(const Shard& s, long long total) {
  return total > s.index ? (total - s.index + s.count - 1) / s.count : 0;
}

void WriteInterleaved(const std::vector<ShardFolder>& by_index, long long total, const fs::path& tmp) {
  const size_t n = by_index.size();
  std::vector<std::ifstream> in(n);
  std::vector<std::string> names(n);
  for (size_t k = 0; k < n; ++k) {
    names[k] = (by_index[k].dir / "predictions.jsonl").string();
    in[k].open(names[k], std::ios::binary);
    if (!in[k]) throw InputError(names[k], "", "a readable predictions.jsonl");
  }
  std::ofstream out(tmp, std::ios::binary);
  if (!out) throw InputError(tmp.string(), "", "a writable file");
  const auto holds = [&](size_t k) {
    return "shard " + by_index[k].shard.ToString() + " of " + std::to_string(total) + " frames holds " +
           std::to_string(ShardLines(by_index[k].shard, total)) + " lines";
  };
  std::string line;
  for (long long job = 0; job < total; ++job) {
    const size_t k = static_cast<size_t>(job % static_cast<long long>(n));
    const long long line_number = job / static_cast<long long>(n) + 1;
    if (!std::getline(in[k], line)) {
      throw InputError(names[k], "line " + std::to_string(line_number),
                       "a prediction line (" + holds(k) + "; the file ends before)");
    }
    out << line << '\n';
  }
  for (size_t k = 0; k < n; ++k) {
    if (std::getline(in[k], line)) {
      throw InputError(names[k], "line " + std::to_string(ShardLines(by_index[k].shard, total) + 1),
                       "the end of the file (" + holds(k) + ")");
    }
  }
  out.close();
  if (!out) throw InputError(tmp.string(), "", "a writable file (disk full?)");
}

}  // namespace

void MergePredictionShards(const std::vector<fs::path>& shards, const fs::path& out, bool force) {
  if (shards.empty()) throw InputError("cpsim merge", "", "at least one prediction shard folder");
  std::vector<ShardFolder> folders;
  for (const auto& dir : shards) folders.push_back(ReadShardMeta(dir));
  const ShardFolder& first = folders.front();
  std::map<int, size_t> by_index;
  for (size_t k = 0; k < folders.size(); ++k) {
    const ShardFolder& f = folders[k];
    const JsonPath at = JsonPath((f.dir / "meta.json").string()) / "info" / "shard";
    const std::string first_meta = (first.dir / "meta.json").string();
    if (f.shard.count != first.shard.count) {
      (at / "count")
          .Fail("the shard count of " + first_meta + " (" + std::to_string(first.shard.count) + ")");
    }
    if (f.frames != first.frames) {
      (at / "frames").Fail("the frame count of " + first_meta + " (" + std::to_string(first.frames) + ")");
    }
    if (f.meta_text != first.meta_text) {
      throw InputError((f.dir / "meta.json").string(), "",
                       "the metadata of " + first_meta +
                           " apart from info.shard (shards of one inference: same "
                           "--data, same options)");
    }
    const auto [it, inserted] = by_index.emplace(f.shard.index, k);
    if (!inserted) {
      (at / "index")
          .Fail("each shard once: shard " + f.shard.ToString() + " is also " +
                folders[it->second].dir.string());
    }
  }
  for (int i = 0; i < first.shard.count; ++i) {
    if (!by_index.count(i)) {
      throw InputError("cpsim merge", "",
                       "all " + std::to_string(first.shard.count) + " prediction shards: shard " +
                           Shard{i, first.shard.count}.ToString() + " is missing");
    }
  }
  std::vector<ShardFolder> ordered;
  for (const auto& [index, k] : by_index) ordered.push_back(folders[k]);

  std::vector<NamedPath> inputs;
  for (const auto& f : folders) inputs.push_back({"shard " + f.shard.ToString(), f.dir});
  CheckOutputApart({"--out", out}, inputs);
  std::error_code ec;
  const bool existed = fs::exists(out, ec);
  PrepareOutputDir(out, force, false, "predictions");
  try {
    WriteAtomicWith(out / "predictions.jsonl",
                    [&](const fs::path& tmp) { WriteInterleaved(ordered, first.frames, tmp); });
    WriteFileAtomic(out / "meta.json", first.meta_text);
  } catch (...) {
    if (!existed) fs::remove_all(out, ec);
    throw;
  }
}

}  // namespace cpsim
