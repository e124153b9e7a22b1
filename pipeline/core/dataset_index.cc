#include "pipeline/core/dataset_index.h"

#include <algorithm>
#include <cstdio>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"

namespace fs = std::filesystem;

namespace cpsim {

OrderedJson ToJson(const DatasetManifest& m) {
  OrderedJson j;
  j["format"] = "cpsim-dataset";
  j["version"] = m.version;
  j["scene"] = m.scene;
  j["category"] = m.category;
  j["seed"] = m.seed;
  j["frame_count"] = m.frame_count;
  j["layout"] = m.layout;
  j["extra"] = m.extra;
  return j;
}

DatasetManifest DatasetManifestFromJson(const Json& j, const JsonPath& at) {
  CheckKeys(j, {"format", "version", "scene", "category", "seed", "frame_count", "layout", "extra"}, at);
  if (GetString(Member(j, "format", at), at / "format") != "cpsim-dataset")
    (at / "format").Fail("\"cpsim-dataset\"");
  DatasetManifest m;
  m.version = static_cast<int>(GetInt(Member(j, "version", at), at / "version", 1, 1000));
  if (m.version != kDatasetVersion)
    (at / "version").Fail("dataset version " + std::to_string(kDatasetVersion));
  // The scene name becomes folder names (--dump-heads, suites): one path component.
  m.scene = GetString(Member(j, "scene", at), at / "scene");
  if (!IsValidNameComponent(m.scene))
    (at / "scene").Fail("a scene name (one path component of [A-Za-z0-9._-], not starting with '.')");
  m.category = GetString(Member(j, "category", at), at / "category");
  if (!IsValidNameComponent(m.category))
    (at / "category").Fail("a category name (one path component of [A-Za-z0-9._-])");
  const Json& s = Member(j, "seed", at);
  if (!s.is_number_unsigned() && !(s.is_number_integer() && s.get<long long>() >= 0))
    (at / "seed").Fail("a non-negative integer");
  m.seed = s.get<unsigned long long>();
  m.frame_count = GetInt(Member(j, "frame_count", at), at / "frame_count", 0, 100000000);
  m.layout = GetString(Member(j, "layout", at), at / "layout");
  const Json& extra = Member(j, "extra", at);
  if (!extra.is_object()) (at / "extra").Fail("an object");
  m.extra = OrderedJson::parse(extra.dump());
  return m;
}

std::string FrameStem(long long frame_index) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06lld", frame_index);
  return buf;
}

fs::path DatasetIndex::AnnotationPath(long long frame_index) const { return FramePath(frame_index, ".json"); }

fs::path DatasetIndex::FramePath(long long frame_index, const std::string& suffix) const {
  return root / "frames" / (FrameStem(frame_index) + suffix);
}

FrameAnnotation DatasetIndex::ReadFrame(long long frame_index) const {
  const fs::path file = AnnotationPath(frame_index);
  FrameAnnotation f = ReadFrameAnnotation(file);
  // The file name is the frame index: a copied or renamed file must not be
  // evaluated as another frame.
  if (f.frame_index != frame_index) {
    throw InputError(file.string(), "key 'frame_index'",
                     "expected " + std::to_string(frame_index) + " (the frame of this file name), got " +
                         std::to_string(f.frame_index));
  }
  return f;
}

DatasetIndex OpenDataset(const fs::path& dir, bool require_complete) {
  const fs::path manifest_path = dir / "manifest.json";
  if (!fs::exists(manifest_path)) {
    throw InputError(dir.string(), "",
                     "a cpsim dataset folder with a manifest.json (made by 'cpsim render')");
  }
  DatasetIndex index;
  index.root = dir;
  index.manifest = DatasetManifestFromJson(ReadJsonFile(manifest_path), JsonPath(manifest_path.string()));
  for (long long i = 0; i < index.manifest.frame_count; ++i) {
    if (fs::exists(index.AnnotationPath(i))) {
      index.frames.push_back(i);
    } else if (require_complete) {
      throw InputError(index.AnnotationPath(i).string(), "",
                       "an annotation for every frame listed in manifest.json (frame " + std::to_string(i) +
                           " is missing; rerun 'cpsim render ... --resume')");
    }
  }
  return index;
}

std::vector<DatasetIndex> OpenDatasets(const fs::path& dir, bool require_complete) {
  if (fs::exists(dir / "manifest.json")) return {OpenDataset(dir, require_complete)};
  const fs::path suite = dir / "suite.json";
  if (!fs::exists(suite)) {
    throw InputError(dir.string(), "", "a dataset folder (manifest.json) or a suite folder (suite.json)");
  }
  const Json j = ReadJsonFile(suite);
  const JsonPath at(suite.string());
  CheckKeys(j, {"format", "version", "datasets"}, at);
  if (GetString(Member(j, "format", at), at / "format") != "cpsim-suite")
    (at / "format").Fail("\"cpsim-suite\"");
  const Json& list = Member(j, "datasets", at);
  if (!list.is_array() || list.empty()) (at / "datasets").Fail("a non-empty list of dataset sub-folders");
  std::vector<DatasetIndex> out;
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string name = GetString(list[i], (at / "datasets")[i]);
    if (!IsValidNameComponent(name)) (at / "datasets")[i].Fail("a sub-folder name (one path component)");
    for (size_t k = 0; k < i; ++k) {
      if (list[k] == list[i])
        (at / "datasets")[i].Fail("each dataset listed once ('" + name + "' is listed before)");
    }
    out.push_back(OpenDataset(dir / name, require_complete));
  }
  return out;
}

void WriteSuiteIndex(const fs::path& dir, const std::vector<std::string>& datasets) {
  OrderedJson j;
  j["format"] = "cpsim-suite";
  j["version"] = 1;
  j["datasets"] = datasets;
  WriteFileAtomic(dir / "suite.json", DumpJson(j));
}

}  // namespace cpsim
