#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>

#include "pipeline/core/annotation.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

FrameAnnotation MakeFrame() {
  FrameAnnotation f;
  f.scene = "mug";
  f.category = "mug";
  f.seed = 42;
  f.frame_index = 3;
  f.intrinsics = Intrinsics::ObjectronPortrait();
  f.cam_from_world = Rigid3(AxisAngle(Vec3(1, 0, 0), 0.4), Vec3(0, 0.1, 1.2));
  f.ground_plane = Plane{Vec3(0, 0.3, 1.0), Vec3(0, -1, 0)};
  f.rgb_file = "000003.png";
  f.file_crc32["rgb"] = 0xcbf43926u;
  ObjectAnnotation o;
  o.category = "mug";
  o.instance_id = 1;
  o.symmetry.type = Symmetry::Type::kContinuousY;
  o.symmetry.training_rotations = 12;
  o.cam_from_object = Rigid3(AxisAngle(Vec3(0, 1, 0), 0.7), Vec3(0.01, 0.02, 0.9));
  o.dims = Vec3(0.12, 0.1, 0.09);
  o.relative_dims = RelativeDims(o.dims);
  o.keypoints_3d = TransformKeypoints(o.cam_from_object, CuboidKeypoints(o.dims));
  o.keypoints_2d = ProjectKeypoints(f.intrinsics, o.keypoints_3d);
  o.keypoint_flags[3].occluded = true;
  o.keypoint_flags[5].supported = true;
  o.visible_fraction = 0.75;
  o.bbox_modal = Box2{1, 2, 3, 4};
  o.attributes["mug"] = true;
  f.objects.push_back(o);
  return f;
}

TEST(Annotation, RoundTripIsExact) {
  const auto dir = testing::TestTempDir();
  const FrameAnnotation f = MakeFrame();
  WriteFrameAnnotation(dir / "a.json", f);
  const FrameAnnotation g = ReadFrameAnnotation(dir / "a.json");
  ASSERT_EQ(g.objects.size(), 1u);
  EXPECT_EQ(g.frame_index, 3);
  EXPECT_EQ(g.seed, 42u);
  EXPECT_EQ(g.intrinsics.fx, f.intrinsics.fx);
  EXPECT_TRUE(testing::PosesNear(g.cam_from_world, f.cam_from_world, 1e-15, 0.0));
  const auto& o = g.objects[0];
  EXPECT_EQ(o.symmetry.type, Symmetry::Type::kContinuousY);
  EXPECT_EQ(o.symmetry.training_rotations, 12);
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(o.keypoints_3d[i], f.objects[0].keypoints_3d[i]);
    EXPECT_EQ(o.keypoints_2d[i], f.objects[0].keypoints_2d[i]);
  }
  EXPECT_TRUE(o.keypoint_flags[3].occluded);
  EXPECT_FALSE(o.keypoint_flags[4].occluded);
  EXPECT_TRUE(o.keypoint_flags[5].supported);
  EXPECT_EQ(o.attributes["mug"], true);
  EXPECT_EQ(g.file_crc32, f.file_crc32);
  EXPECT_EQ(ToJson(g)["image"]["crc32"]["rgb"], "cbf43926");
  // Writing what was read gives the same bytes.
  WriteFrameAnnotation(dir / "b.json", g);
  EXPECT_EQ(ReadFileBytes(dir / "a.json"), ReadFileBytes(dir / "b.json"));
}

TEST(Annotation, MalformedFieldsAreNamed) {
  const auto dir = testing::TestTempDir();
  OrderedJson j = ToJson(MakeFrame());
  struct Case {
    std::function<void(OrderedJson&)> corrupt;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {[](OrderedJson& x) { x["objects"][0]["keypoints_2d"].erase(8); }, "objects[0].keypoints_2d"},
      {[](OrderedJson& x) { x["objects"][0]["dims"][1] = -0.1; }, "objects[0].dims"},
      {[](OrderedJson& x) { x["intrinsics"]["fx"] = 0.0; }, "intrinsics.fx"},
      {[](OrderedJson& x) { x["objects"][0]["visible_fraction"] = 1.5; }, "objects[0].visible_fraction"},
      {[](OrderedJson& x) { x["version"] = 99; }, "version"},
      {[](OrderedJson& x) { x["unexpected"] = 1; }, "unexpected"},
      {[](OrderedJson& x) { x["objects"][0]["symmetry"]["type"] = "spherical"; }, "symmetry.type"},
      {[](OrderedJson& x) { x["image"]["width"] = 100000; }, "image.width"},
      {[](OrderedJson& x) { x["image"]["crc32"]["rgb"] = "cbf4392"; }, "image.crc32.rgb"},
      {[](OrderedJson& x) { x["image"]["crc32"]["rgb"] = "cbf4392g"; }, "image.crc32.rgb"},
      {[](OrderedJson& x) { x["image"]["crc32"]["rgb"] = 12345; }, "image.crc32.rgb"},
      // A CRC-32 for a file the annotation does not name.
      {[](OrderedJson& x) { x["image"]["crc32"]["depth"] = "00000000"; }, "image.crc32.depth"},
      {[](OrderedJson& x) { x["image"]["crc32"]["png"] = "00000000"; }, "image.crc32"},
      {[](OrderedJson& x) { x["image"]["crc32"] = "cbf43926"; }, "image.crc32"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    OrderedJson bad = j;
    cases[i].corrupt(bad);
    const auto file = dir / ("bad" + std::to_string(i) + ".json");
    WriteFileAtomic(file, bad.dump());
    try {
      ReadFrameAnnotation(file);
      ADD_FAILURE() << "case " << i << " was accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file.string()), std::string::npos) << what;
      EXPECT_NE(what.find(cases[i].expect), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos);
    }
  }
}

// An annotation without CRC-32s (another tool's, or one written before cpsim
// recorded them) reads, and writes back without them.
TEST(Annotation, CrcsAreOptional) {
  const auto dir = testing::TestTempDir();
  OrderedJson j = ToJson(MakeFrame());
  j["image"].erase("crc32");
  WriteFileAtomic(dir / "a.json", j.dump(1) + "\n");
  const FrameAnnotation g = ReadFrameAnnotation(dir / "a.json");
  EXPECT_TRUE(g.file_crc32.empty());
  EXPECT_FALSE(ToJson(g)["image"].contains("crc32"));
}

TEST(DatasetIndex, OpensCompleteAndRejectsIncomplete) {
  const auto dir = testing::TestTempDir();
  DatasetManifest m;
  m.scene = "mug";
  m.category = "mug";
  m.frame_count = 2;
  WriteFileAtomic(dir / "manifest.json", DumpJson(ToJson(m)));
  FrameAnnotation f = MakeFrame();
  f.frame_index = 0;
  WriteFrameAnnotation(dir / "frames" / (FrameStem(0) + ".json"), f);
  EXPECT_THROW(OpenDataset(dir), InputError);
  const DatasetIndex partial = OpenDataset(dir, /*require_complete=*/false);
  EXPECT_EQ(partial.frames, std::vector<long long>{0});
  f.frame_index = 1;
  WriteFrameAnnotation(dir / "frames" / (FrameStem(1) + ".json"), f);
  const DatasetIndex full = OpenDataset(dir);
  EXPECT_EQ(full.frames.size(), 2u);
  EXPECT_EQ(full.ReadFrame(1).frame_index, 1);
  EXPECT_EQ(FrameStem(42), "000042");
}

// Shards rendering into one shared folder: preparing it (--resume) removes only
// the temporaries whose writer is gone, never a running writer's.
TEST(FsUtil, PreparingAFolderKeepsARunningWritersTemporaries) {
  namespace fs = std::filesystem;
  const auto dir = testing::TestTempDir() / "shared";
  PrepareOutputDir(dir, false, false, "dataset");
  fs::create_directories(dir / "frames");
  // This process is a running writer: its temporary's name carries this host and pid.
  const fs::path mine = TempPathFor(dir / "frames" / "000001.png");
  const std::string name = mine.filename().string();
  const size_t tag = name.rfind(".tmp-") + 5, dash = name.rfind('-');
  ASSERT_GT(dash, tag);
  const std::string host = name.substr(tag, dash - tag);
  EXPECT_EQ(name.substr(dash + 1), std::to_string(::getpid()));
  // A writer of this host that is gone: a child that has exited.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const fs::path gone = dir / "frames" / ("000002.png.tmp-" + host + "-" + std::to_string(child));
  const fs::path other_fresh = dir / "frames" / "000003.png.tmp-othermachine-12";
  const fs::path other_old = dir / "frames" / "000004.png.tmp-othermachine-13";
  const fs::path old_form = dir / "frames" / "000005.png.tmp-14";
  for (const fs::path& p : {mine, gone, other_fresh, other_old, old_form}) {
    std::ofstream(p) << "partial";
    ASSERT_TRUE(fs::exists(p)) << p;
  }
  fs::last_write_time(other_old, fs::file_time_type::clock::now() - std::chrono::hours(48));
  EXPECT_FALSE(IsStaleTemporary(mine));
  EXPECT_TRUE(IsStaleTemporary(gone));
  EXPECT_FALSE(IsStaleTemporary(other_fresh));
  EXPECT_TRUE(IsStaleTemporary(other_old));
  EXPECT_TRUE(IsStaleTemporary(other_fresh, std::chrono::seconds(-1)));  // any age counts as old
  EXPECT_TRUE(IsStaleTemporary(old_form));
  PrepareOutputDir(dir, false, true, "dataset");
  EXPECT_TRUE(fs::exists(mine));
  EXPECT_FALSE(fs::exists(gone));
  EXPECT_TRUE(fs::exists(other_fresh));
  EXPECT_FALSE(fs::exists(other_old));
  EXPECT_FALSE(fs::exists(old_form));
}

TEST(FsUtil, OutputDirNeedsForce) {
  const auto dir = testing::TestTempDir() / "out";
  PrepareOutputDir(dir, false, false, "report");
  EXPECT_EQ(OutputMarkerKind(dir), "report");
  WriteFileAtomic(dir / "x.txt", "hello");
  EXPECT_THROW(PrepareOutputDir(dir, false, false, "report"), InputError);
  WriteFileAtomic(dir / "stale.png.tmp-123", "partial");
  PrepareOutputDir(dir, false, true, "report");  // resume keeps content, drops temporaries
  EXPECT_TRUE(std::filesystem::exists(dir / "x.txt"));
  EXPECT_FALSE(std::filesystem::exists(dir / "stale.png.tmp-123"));
  // --force replaces only a previous output of the same kind.
  EXPECT_THROW(PrepareOutputDir(dir, true, false, "dataset"), InputError);
  EXPECT_TRUE(std::filesystem::exists(dir / "x.txt"));
  PrepareOutputDir(dir, true, false, "report");
  EXPECT_FALSE(std::filesystem::exists(dir / "x.txt"));
  EXPECT_EQ(OutputMarkerKind(dir), "report");
}

// A folder cpsim did not mark holds someone else's files: --force never deletes them.
TEST(FsUtil, ForceNeverClearsAFolderWithoutTheMarker) {
  const auto dir = testing::TestTempDir() / "foreign";
  WriteFileAtomic(dir / "thesis.tex", "precious");
  try {
    PrepareOutputDir(dir, true, false, "predictions");
    FAIL() << "a foreign folder was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(kOutputMarkerName), std::string::npos) << e.what();
  }
  EXPECT_EQ(ReadFileBytes(dir / "thesis.tex"), "precious");
  // A marker that does not parse is no marker.
  WriteFileAtomic(dir / kOutputMarkerName, "{\"format\": \"cpsim-output\", \"kind\": ");
  EXPECT_EQ(OutputMarkerKind(dir), "");
  EXPECT_THROW(PrepareOutputDir(dir, true, false, "predictions"), InputError);
  EXPECT_EQ(ReadFileBytes(dir / "thesis.tex"), "precious");
}

TEST(FsUtil, OverlapOfOutputAndInputIsRefused) {
  namespace fs = std::filesystem;
  const fs::path base = testing::TestTempDir() / "overlap";
  fs::create_directories(base / "ds" / "frames");
  fs::create_directories(base / "other");
  fs::create_directory_symlink(base / "ds", base / "link");
  const NamedPath data{"--data", base / "ds"};
  EXPECT_THROW(CheckOutputApart({"--out", base / "ds"}, {data}), InputError);  // is
  EXPECT_THROW(CheckOutputApart({"--out", base / "ds" / "pred"}, {data}),
               InputError);                                                      // inside (missing yet)
  EXPECT_THROW(CheckOutputApart({"--out", base}, {data}), InputError);           // contains
  EXPECT_THROW(CheckOutputApart({"--out", base / "link"}, {data}), InputError);  // through a link
  EXPECT_THROW(CheckOutputApart({"--out", base / "other" / ".." / "ds"}, {data}),
               InputError);  // through '..'
  EXPECT_NO_THROW(CheckOutputApart({"--out", base / "other"}, {data}));
  EXPECT_NO_THROW(CheckOutputApart({"--out", base / "ds2"}, {data}));  // a common prefix is not containment
  try {
    CheckOutputApart({"--out", base / "ds" / "x"}, {{"--heads", base / "h"}, data});
    FAIL();
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("--out"), std::string::npos) << m;
    EXPECT_NE(m.find("lies inside --data"), std::string::npos) << m;
  }
}

TEST(FsUtil, BoundedReadsRefuseDevicesFoldersAndLargeFiles) {
  namespace fs = std::filesystem;
  EXPECT_THROW(ReadFileBytes("/dev/zero"), InputError);
  const fs::path dir = testing::TestTempDir() / "bounded";
  fs::create_directories(dir);
  EXPECT_THROW(ReadFileBytes(dir), InputError);
  WriteFileAtomic(dir / "big.json", std::string(2000, ' '));
  EXPECT_THROW(ReadFileBytes(dir / "big.json", 1999), InputError);
  EXPECT_EQ(ReadFileBytes(dir / "big.json", 2000).size(), 2000u);
  fs::create_symlink(dir / "loop_a", dir / "loop_b");
  fs::create_symlink(dir / "loop_b", dir / "loop_a");
  try {
    ReadFileBytes(dir / "loop_a");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("loop of symbolic links"), std::string::npos) << e.what();
  }
  const std::string long_name(100000, 'a');
  try {
    ReadFileBytes(dir / long_name);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_LT(std::string(e.what()).size(), 600u) << "the name is shown shortened";
  }
}

TEST(FsUtil, NamesFromDataAreOnePathComponent) {
  for (const char* ok : {"mug", "cereal_box", "mug-2.v1", "A9"}) EXPECT_TRUE(IsValidNameComponent(ok)) << ok;
  for (const char* bad : {"", ".", "..", "../x", "/abs", "a/b", ".hidden", "a b", "a\\b", "x\n"}) {
    EXPECT_FALSE(IsValidNameComponent(bad)) << bad;
  }
  EXPECT_FALSE(IsValidNameComponent(std::string(129, 'a')));
  EXPECT_TRUE(IsValidNameComponent(std::string(128, 'a')));
  namespace fs = std::filesystem;
  const fs::path base = testing::TestTempDir() / "inside";
  fs::create_directories(base / "frames");
  EXPECT_EQ(ResolveInside(base, "frames/x.png", "f", "k"), base / "frames/x.png");
  EXPECT_THROW(ResolveInside(base, "../x.png", "f", "k"), InputError);
  EXPECT_THROW(ResolveInside(base, "/etc/passwd", "f", "k"), InputError);
  fs::create_directory_symlink("/tmp", base / "out_link");
  EXPECT_THROW(ResolveInside(base, "out_link/x.png", "f", "k"), InputError);
}

}  // namespace
}  // namespace cpsim
