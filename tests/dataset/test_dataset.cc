// Dataset-level checks of the simulator: the annotation agrees with the image,
// rendering is a pure function of (scene, seed, frame) whatever the thread count,
// shards merge into the single-machine dataset, and --resume completes exactly.
#include <gtest/gtest.h>

#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <utility>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "sim/dataset/render_job.h"
#include "sim/scene/scene_spec.h"
#include "tests/testing/matchers.h"

namespace fs = std::filesystem;

namespace cpsim::sim {
namespace {

// A small cereal-box scene: one box-shaped target, no distractors, no backdrop,
// so every non-object pixel shows the ground plane.
SceneSpec PlainBoxScene(int width = 160, int height = 200) {
  const std::string yaml = R"(version: 1
category: cereal_box
seed: 11
image: {width: )" + std::to_string(width) +
                           ", height: " + std::to_string(height) + R"(}
targets: {count: [1, 1]}
distractors: {count: [0, 0]}
backdrop: {enabled: false}
render: {samples_per_pixel: 1}
)";
  return ParseScene(yaml, "plain_box.yaml");
}

// Small scene with everything switched on (distractors, several targets, AA).
SceneSpec BusyScene() {
  const std::string yaml = R"(version: 1
category: mug
seed: 5
image: {width: 120, height: 160}
targets: {count: [1, 3]}
distractors: {count: [1, 3]}
render: {samples_per_pixel: 4}
)";
  return ParseScene(yaml, "busy.yaml");
}

std::uint32_t IdAt(const RenderedFrame& f, int x, int y) { return f.instance_id[f.PixelIndex(x, y)]; }

TEST(GroundTruth, VisibleFaceCentresShowTheObject) {
  const SceneSpec spec = PlainBoxScene();
  int checked = 0;
  for (long long i = 0; i < 6; ++i) {
    const RenderedDatasetFrame r = RenderOneFrame(spec, spec.seed, i, 2);
    const FrameAnnotation& a = r.annotation;
    for (const ObjectAnnotation& o : a.objects) {
      ASSERT_TRUE(o.is_target);
      const Mat3 rot = o.cam_from_object.RotationMatrix();
      for (int f = 0; f < 6; ++f) {
        // Face centre and outward normal in the camera frame.
        Vec3 centre = Vec3::Zero();
        for (int c = 0; c < 4; ++c) centre += o.keypoints_3d[kCuboidFaces[f][c]];
        centre /= 4.0;
        const int axis = f / 2;
        const double sign = (f % 2 == 0) ? 1.0 : -1.0;
        const Vec3 normal = sign * rot.col(axis);
        // Front-facing (the camera centre, the origin, is on the outer side) by a margin.
        const Vec3 to_camera = -centre.normalized();
        if (normal.dot(to_camera) < 0.2) continue;
        const Vec2 px = a.intrinsics.Project(centre);
        const int x = static_cast<int>(std::lround(px.x()));
        const int y = static_cast<int>(std::lround(px.y()));
        if (x < 0 || y < 0 || x >= a.intrinsics.width || y >= a.intrinsics.height) continue;
        EXPECT_EQ(IdAt(r.frame, x, y), static_cast<std::uint32_t>(o.instance_id))
            << "frame " << i << " face " << f << " at (" << x << ", " << y << ")";
        // The depth there is the face plane met by that pixel's ray.
        const Vec3 ray = a.intrinsics.Unproject(Vec2(x, y));
        const double t = normal.dot(centre) / normal.dot(ray);
        EXPECT_NEAR(r.frame.depth[r.frame.PixelIndex(x, y)], t, 1e-4 * t);
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 6);  // at least one face per frame
}

TEST(GroundTruth, GroundPlanePointsProjectWhereTheirRaysMeetThePlane) {
  const SceneSpec spec = PlainBoxScene();
  const RenderedDatasetFrame r = RenderOneFrame(spec, spec.seed, 3, 2);
  const FrameAnnotation& a = r.annotation;
  const Plane& g = a.ground_plane;
  int checked = 0;
  for (int y = 0; y < a.intrinsics.height; y += 7) {
    for (int x = 0; x < a.intrinsics.width; x += 7) {
      const Vec3 ray = a.intrinsics.Unproject(Vec2(x, y));
      const double denom = g.normal.dot(ray);
      if (std::abs(denom) < 1e-6) continue;
      const double t = g.normal.dot(g.point) / denom;  // ray from the camera centre (origin)
      if (!(t > 0)) continue;
      const Vec3 p = t * ray;  // the plane point the pixel's ray meets
      // It projects back onto the pixel centre.
      EXPECT_TRUE(testing::VecNear(a.intrinsics.Project(p), Vec2(x, y), 1e-6));
      if (IdAt(r.frame, x, y) != 0) continue;  // the object covers it
      const Vec3 p_world = a.cam_from_world.Inverse() * p;
      if (std::max(std::abs(p_world.x()), std::abs(p_world.z())) > 5.9)
        continue;  // beyond the 6 m ground quad
      // The image shows the plane there: depth = p.z (the ground quad is large).
      EXPECT_NEAR(r.frame.depth[r.frame.PixelIndex(x, y)], p.z(), 1e-4 * p.z()) << x << "," << y;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  // The box rests on the plane: its 4 bottom corners lie on it.
  const ObjectAnnotation& o = a.objects[0];
  for (int i : {1, 2, 5, 6}) EXPECT_NEAR(g.SignedDistance(o.keypoints_3d[i]), 0.0, 1e-9);
  // A box's corners are on its surface.
  for (int i = 1; i < 9; ++i) EXPECT_TRUE(o.keypoint_flags[i].supported) << i;
  EXPECT_FALSE(o.keypoint_flags[0].supported);
}

TEST(GroundTruth, FlagsAndFractionsAreConsistent) {
  const SceneSpec spec = BusyScene();
  for (long long i = 0; i < 4; ++i) {
    const RenderedDatasetFrame r = RenderOneFrame(spec, spec.seed, i, 2);
    for (const ObjectAnnotation& o : r.annotation.objects) {
      EXPECT_GE(o.visible_fraction, 0.0);
      EXPECT_LE(o.visible_fraction, 1.0);
      for (int k = 0; k < 9; ++k) {
        const auto& fl = o.keypoint_flags[k];
        EXPECT_FALSE(fl.occluded && fl.self_occluded);
        EXPECT_EQ(fl.in_image,
                  o.keypoints_3d[k].z() > 0 && r.annotation.intrinsics.Contains(o.keypoints_2d[k]));
      }
      // Visible pixels equal the count of the id image.
      long long count = 0;
      for (auto id : r.frame.instance_id) count += id == static_cast<std::uint32_t>(o.instance_id);
      EXPECT_EQ(count, o.visible_pixels);
      if (o.visible_pixels > 0) {
        EXPECT_LE(o.bbox_modal.x_min, o.bbox_modal.x_max);
        // The modal box lies inside the amodal box.
        EXPECT_GE(o.bbox_modal.x_min, o.bbox_amodal.x_min);
        EXPECT_LE(o.bbox_modal.x_max, o.bbox_amodal.x_max);
      }
    }
  }
}

std::string Checksum(const fs::path& dir) {
  // File names and bytes of every file under dir, in sorted order.
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), dir));
  }
  std::sort(files.begin(), files.end());
  std::uint64_t h = 0xcbf29ce484222325ULL;
  std::string listing;
  for (const auto& f : files) {
    listing += f.string() + "\n";
    for (unsigned char c : ReadFileBytes(dir / f)) h = (h ^ c) * 0x100000001b3ULL;
  }
  return listing + std::to_string(h);
}

RenderJobOptions JobOptions(const fs::path& out, long long frames, int threads) {
  RenderJobOptions o;
  o.out = out;
  o.frames = frames;
  o.threads = threads;
  o.progress = ProgressMode::kNone;
  return o;
}

TEST(RenderJob, SameBytesTwiceAndWithOneOrTwoThreads) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  RenderDataset(spec, JobOptions(dir / "a", 3, 1));
  RenderDataset(spec, JobOptions(dir / "b", 3, 2));
  RenderDataset(spec, JobOptions(dir / "c", 3, 2));
  const std::string a = Checksum(dir / "a");
  EXPECT_EQ(a, Checksum(dir / "b"));
  EXPECT_EQ(a, Checksum(dir / "c"));
  EXPECT_NE(a.find("frames/000002.png"), std::string::npos);
  // A different seed gives different bytes.
  RenderJobOptions other = JobOptions(dir / "d", 3, 2);
  other.seed = 6;
  RenderDataset(spec, other);
  EXPECT_NE(a, Checksum(dir / "d"));
}

// Several frames in flight (each worker tracing, encoding and writing its own
// frame, the annotations written in frame order): the bytes of a serial run
// for any thread count, also with more threads than frames and with the
// frames-in-flight window exceeded (12 frames, 2 workers: window 8).
TEST(RenderJob, FramesInFlightGiveTheSerialBytesForAnyThreadCount) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  RenderDataset(spec, JobOptions(dir / "t1", 12, 1));
  const std::string serial = Checksum(dir / "t1");
  for (int t : {2, 3, 5}) {
    const fs::path out = dir / ("t" + std::to_string(t));
    const RenderJobResult r = RenderDataset(spec, JobOptions(out, 12, t));
    EXPECT_EQ(r.rendered, 12);
    EXPECT_EQ(Checksum(out), serial) << t << " threads";
  }
  // More threads than frames: the frame is traced on several threads.
  RenderDataset(spec, JobOptions(dir / "one1", 1, 1));
  RenderDataset(spec, JobOptions(dir / "one4", 1, 4));
  EXPECT_EQ(Checksum(dir / "one1"), Checksum(dir / "one4"));
}

// A frame that fails to write stops the job with that error; the frames before
// it are complete (their annotations written), none after it is marked complete.
TEST(RenderJob, AWriteErrorStopsAtThatFrameAndKeepsTheFramesBefore) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  const fs::path out = dir / "d";
  RenderDataset(spec, JobOptions(out, 8, 2));
  // Interrupted after frame 1; a folder now stands where frame 5's PNG goes,
  // so renaming the PNG into place fails.
  for (int i = 2; i < 8; ++i) fs::remove(out / "frames" / (FrameStem(i) + ".json"));
  fs::remove(out / "frames" / "000005.png");
  fs::create_directories(out / "frames" / "000005.png" / "x");
  RenderJobOptions o = JobOptions(out, 8, 2);
  o.resume = true;
  EXPECT_THROW(RenderDataset(spec, o), std::exception);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(fs::exists(out / "frames" / (FrameStem(i) + ".json"))) << i;
  for (int i = 5; i < 8; ++i) EXPECT_FALSE(fs::exists(out / "frames" / (FrameStem(i) + ".json"))) << i;
}

// Rendering without pictures (ground truth only), then filling the pictures
// with --resume, gives the bytes of a render with pictures from the start;
// until then the manifest and the annotations say which frames have none.
TEST(RenderJob, FramesWithoutPicturesFillToTheEagerBytes) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  RenderDataset(spec, JobOptions(dir / "eager", 5, 2));
  const std::string eager = Checksum(dir / "eager");
  RenderJobOptions lazy = JobOptions(dir / "lazy", 5, 2);
  lazy.images = false;
  RenderDataset(spec, lazy);
  const DatasetIndex index = OpenDataset(dir / "lazy");
  EXPECT_TRUE(ManifestImagesPartial(index.manifest));
  EXPECT_FALSE(ManifestImagesPartial(OpenDataset(dir / "eager").manifest));
  for (int i = 0; i < 5; ++i) {
    // The annotation alone: no image file, every ground-truth value as eager.
    FrameAnnotation a = index.ReadFrame(i);
    EXPECT_EQ(a.rgb_file, "") << i;
    EXPECT_EQ(a.depth_file, "") << i;
    EXPECT_EQ(a.instance_file, "") << i;
    for (const char* ext : {".png", ".depth.exr", ".id.exr"}) {
      EXPECT_FALSE(fs::exists(dir / "lazy" / "frames" / (FrameStem(i) + ext))) << i << ext;
    }
    const FrameAnnotation e = OpenDataset(dir / "eager").ReadFrame(i);
    a.rgb_file = e.rgb_file;
    a.depth_file = e.depth_file;
    a.instance_file = e.instance_file;
    EXPECT_TRUE(a.file_crc32.empty()) << i;   // no file, no CRC-32
    EXPECT_EQ(e.file_crc32.size(), 3u) << i;  // rgb, depth, instance
    a.file_crc32 = e.file_crc32;
    EXPECT_EQ(DumpJson(ToJson(a)), DumpJson(ToJson(e))) << i;
  }
  // Every reader of pixels refuses such a frame with one line naming it.
  try {
    ReadFrameRgb(dir / "lazy", index.ReadFrame(2));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000002.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("image.rgb"), std::string::npos) << e.what();
  }
  // The pictures of two frames only (what `cpsim run` adds for its report):
  // those two frames are the eager bytes, the manifest still says partial.
  RenderJobOptions some = JobOptions(dir / "lazy", 5, 2);
  some.resume = true;
  some.only_frames = {3, 1};
  EXPECT_EQ(RenderDataset(spec, some).rendered, 2);
  EXPECT_TRUE(ManifestImagesPartial(OpenDataset(dir / "lazy").manifest));
  for (int i : {1, 3}) {
    for (const char* ext : {".json", ".png", ".depth.exr", ".id.exr"}) {
      EXPECT_EQ(ReadFileBytes(dir / "lazy" / "frames" / (FrameStem(i) + ext), kMaxImageBytes),
                ReadFileBytes(dir / "eager" / "frames" / (FrameStem(i) + ext), kMaxImageBytes))
          << i << ext;
    }
  }
  EXPECT_EQ(OpenDataset(dir / "lazy").ReadFrame(0).rgb_file, "");
  // A plain --resume renders the remaining pictures: every byte as eager.
  RenderJobOptions fill = JobOptions(dir / "lazy", 5, 1);
  fill.resume = true;
  const RenderJobResult r = RenderDataset(spec, fill);
  EXPECT_EQ(r.rendered, 3);
  EXPECT_EQ(r.skipped, 2);
  EXPECT_EQ(Checksum(dir / "lazy"), eager);
  // Resuming a complete dataset without pictures keeps it complete.
  lazy.resume = true;
  EXPECT_EQ(RenderDataset(spec, lazy).rendered, 0);
  EXPECT_EQ(Checksum(dir / "lazy"), eager);
}

// Each annotation records the CRC-32 of each image file it names (computed
// here with zlib on the bytes read back), and the frame readers refuse a file
// of the same size and format that is not the one written (another frame's).
TEST(RenderJob, AnnotationsRecordTheCrcOfEachImageFileAndReadersCheckIt) {
  const auto dir = testing::TestTempDir();
  const fs::path out = dir / "d";
  RenderDataset(BusyScene(), JobOptions(out, 2, 2));
  const DatasetIndex index = OpenDataset(out);
  for (int i = 0; i < 2; ++i) {
    const FrameAnnotation a = index.ReadFrame(i);
    ASSERT_EQ(a.file_crc32.size(), 3u);
    for (const auto& [key, name] : {std::pair<std::string, std::string>{"rgb", a.rgb_file},
                                    {"depth", a.depth_file},
                                    {"instance", a.instance_file}}) {
      const std::string bytes = ReadFileBytes(out / "frames" / name, kMaxImageBytes);
      const uLong crc = crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()),
                              static_cast<uInt>(bytes.size()));
      EXPECT_EQ(a.file_crc32.at(key), static_cast<std::uint32_t>(crc)) << i << " " << key;
    }
  }
  const FrameAnnotation a1 = index.ReadFrame(1);
  EXPECT_NO_THROW(VerifyDatasetFrame(out, 1));
  // Frame 0's files in frame 1's place: same size, same format, other bytes.
  for (const auto& [key, ext] : {std::pair<std::string, std::string>{"rgb", ".png"},
                                 {"depth", ".depth.exr"},
                                 {"instance", ".id.exr"}}) {
    const fs::path mine = out / "frames" / ("000001" + ext);
    const std::string kept = ReadFileBytes(mine, kMaxImageBytes);
    WriteFileAtomic(mine, ReadFileBytes(out / "frames" / ("000000" + ext), kMaxImageBytes));
    try {
      if (key == "rgb") {
        ReadFrameRgb(out, a1);
      } else {
        ReadFrameExr(out, a1, key);
      }
      ADD_FAILURE() << key << ": another frame's file was accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("000001" + ext), std::string::npos) << what;
      EXPECT_NE(what.find("image.crc32." + key), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
    EXPECT_THROW(VerifyDatasetFrame(out, 1), InputError) << key;
    WriteFileAtomic(mine, kept);
    EXPECT_NO_THROW(VerifyDatasetFrame(out, 1)) << key;
  }
}

TEST(RenderJob, ShardsMergeIntoTheSingleMachineDataset) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  RenderDataset(spec, JobOptions(dir / "whole", 5, 2));
  for (int s = 0; s < 3; ++s) {
    RenderJobOptions o = JobOptions(dir / ("shard" + std::to_string(s)), 5, 1);
    o.shard = Shard{s, 3};
    RenderDataset(spec, o);
  }
  MergeDatasets({dir / "shard0", dir / "shard1", dir / "shard2"}, dir / "merged", false);
  EXPECT_EQ(Checksum(dir / "whole"), Checksum(dir / "merged"));
  // Shards can also fill one shared folder.
  for (int s : {2, 0, 1}) {
    RenderJobOptions o = JobOptions(dir / "shared", 5, 1);
    o.shard = Shard{s, 3};
    RenderDataset(spec, o);
  }
  EXPECT_EQ(Checksum(dir / "whole"), Checksum(dir / "shared"));
  // A missing shard is refused.
  EXPECT_THROW(MergeDatasets({dir / "shard0", dir / "shard1"}, dir / "bad", false), InputError);
}

TEST(RenderJob, ResumeCompletesExactlyAndExistingFolderNeedsForce) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = BusyScene();
  RenderDataset(spec, JobOptions(dir / "whole", 4, 2));
  RenderDataset(spec, JobOptions(dir / "partial", 4, 2));
  // Simulate an interruption: frame 1 incomplete (annotation missing, a temporary left).
  fs::remove(dir / "partial" / "frames" / "000001.json");
  fs::remove(dir / "partial" / "frames" / "000003.json");
  WriteFileAtomic(dir / "partial" / "frames" / "000003.png.tmp-999", "partial bytes");
  EXPECT_THROW(RenderDataset(spec, JobOptions(dir / "partial", 4, 2)), InputError);  // needs --resume/--force
  RenderJobOptions resume = JobOptions(dir / "partial", 4, 2);
  resume.resume = true;
  const RenderJobResult r = RenderDataset(spec, resume);
  EXPECT_EQ(r.rendered, 2);
  EXPECT_EQ(r.skipped, 2);
  EXPECT_EQ(Checksum(dir / "whole"), Checksum(dir / "partial"));
  // Resuming with another seed is refused (different manifest).
  resume.seed = 99;
  EXPECT_THROW(RenderDataset(spec, resume), InputError);
}

TEST(RenderJob, ExportsAreWritten) {
  const auto dir = testing::TestTempDir();
  const SceneSpec spec = PlainBoxScene(96, 128);
  RenderJobOptions o = JobOptions(dir / "cp", 1, 2);
  o.write.format = ExportFormat::kCenterPose;
  RenderDataset(spec, o);
  EXPECT_TRUE(fs::exists(dir / "cp" / "centerpose" / "000000.json"));
  EXPECT_TRUE(fs::exists(dir / "cp" / "centerpose" / "000000.png"));
  const DatasetIndex index = OpenDataset(dir / "cp");
  EXPECT_EQ(index.manifest.layout, "centerpose");
  // The EXR files hold the same depth and ids as a fresh render.
  const RenderedDatasetFrame again = RenderOneFrame(spec, spec.seed, 0, 1);
  const ExrImage depth = ReadExr(dir / "cp" / "frames" / "000000.depth.exr");
  ASSERT_NE(depth.Find("Z"), nullptr);
  EXPECT_EQ(depth.Find("Z")->f, again.frame.depth);
  const ExrImage ids = ReadExr(dir / "cp" / "frames" / "000000.id.exr");
  ASSERT_NE(ids.Find("id"), nullptr);
  EXPECT_EQ(ids.Find("id")->u, again.frame.instance_id);
}

}  // namespace
}  // namespace cpsim::sim
