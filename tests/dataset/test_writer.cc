// The file writer: the PNG encoder settings are what docs/datasets.md says
// (read back from the PNG bytes with zlib, independently of OpenCV/libpng),
// every setting round-trips losslessly, the concurrent writer gives the bytes
// of the serial one, and a failed file leaves the frame unmarked.
#include <gtest/gtest.h>

#include <zlib.h>

#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "sim/dataset/render_job.h"
#include "sim/dataset/writer.h"
#include "sim/scene/scene_spec.h"
#include "tests/testing/matchers.h"

namespace fs = std::filesystem;

namespace cpsim::sim {
namespace {

// A busy frame (textures, several objects, sensor noise): the PNG filters have
// something to choose between.
const RenderedDatasetFrame& BusyFrame() {
  static const RenderedDatasetFrame f = [] {
    const SceneSpec spec = ParseScene(R"(version: 1
category: mug
seed: 5
image: {width: 120, height: 160}
targets: {count: [2, 2]}
distractors: {count: [2, 2]}
render: {samples_per_pixel: 2}
)",
                                      "busy.yaml");
    return RenderOneFrame(spec, spec.seed, 0, 2);
  }();
  return f;
}

struct PngStream {
  int width = 0;
  int height = 0;
  std::uint8_t zlib_header[2] = {0, 0};
  std::vector<std::uint8_t> raw;  // inflated scanlines: filter byte + 3 * width bytes per row
};

std::uint32_t Be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

// Parses the chunks of an 8-bit RGB PNG and inflates its IDAT stream.
PngStream Inflate(const std::vector<std::uint8_t>& png) {
  PngStream s;
  std::vector<std::uint8_t> idat;
  EXPECT_GE(png.size(), 8u);
  for (size_t p = 8; p + 12 <= png.size();) {
    const std::uint32_t n = Be32(&png[p]);
    const std::string type(reinterpret_cast<const char*>(&png[p + 4]), 4);
    if (type == "IHDR") {
      s.width = static_cast<int>(Be32(&png[p + 8]));
      s.height = static_cast<int>(Be32(&png[p + 12]));
      EXPECT_EQ(png[p + 16], 8);  // bit depth
      EXPECT_EQ(png[p + 17], 2);  // colour type RGB
    }
    if (type == "IDAT") idat.insert(idat.end(), png.begin() + p + 8, png.begin() + p + 8 + n);
    p += 12 + n;
  }
  EXPECT_GE(idat.size(), 2u);
  s.zlib_header[0] = idat[0];
  s.zlib_header[1] = idat[1];
  uLongf size = static_cast<uLongf>(s.height) * (1 + 3 * s.width);
  s.raw.resize(size);
  EXPECT_EQ(uncompress(s.raw.data(), &size, idat.data(), static_cast<uLong>(idat.size())), Z_OK);
  EXPECT_EQ(size, s.raw.size());
  return s;
}

std::set<int> FilterTypes(const PngStream& s) {
  std::set<int> types;
  for (int y = 0; y < s.height; ++y) types.insert(s.raw[static_cast<size_t>(y) * (1 + 3 * s.width)]);
  return types;
}

// zlib header FLEVEL (RFC 1950: bits 6-7 of FLG). zlib writes 0 for levels 0-1
// or the RLE / Huffman-only strategies, 1 for levels 2-5, 2 for 6, 3 for 7-9.
int ZlibLevelClass(const PngStream& s) { return s.zlib_header[1] >> 6; }

std::vector<std::uint8_t> DecodeRgb(const std::vector<std::uint8_t>& png) {
  const cv::Mat bgr = cv::imdecode(png, cv::IMREAD_COLOR);
  std::vector<std::uint8_t> rgb(bgr.total() * 3);
  for (size_t i = 0; i < bgr.total(); ++i) {
    for (int c = 0; c < 3; ++c) rgb[3 * i + c] = bgr.data[3 * i + 2 - c];
  }
  return rgb;
}

TEST(Writer, PngFastUsesTheSubFilterAtLevelOne) {
  const RenderedFrame& frame = BusyFrame().frame;
  const std::vector<std::uint8_t> fast = EncodePng(frame, WriteOptions::kPngFast);
  const PngStream s = Inflate(fast);
  EXPECT_EQ(s.width, frame.width);
  EXPECT_EQ(s.height, frame.height);
  EXPECT_EQ(FilterTypes(s), std::set<int>({1}));  // SUB on every row
  EXPECT_EQ(ZlibLevelClass(s), 0);                // fastest class (level 1, RLE)
  EXPECT_EQ(DecodeRgb(fast), frame.rgb);          // lossless
}

TEST(Writer, PngLevelsUseAdaptiveFiltersAndTheirLevel) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");  // OpenCV keeps worker threads
  const RenderedFrame& frame = BusyFrame().frame;
  for (int level : {0, 1, 6, 9}) {
    SCOPED_TRACE(level);
    const std::vector<std::uint8_t> png = EncodePng(frame, level);
    const PngStream s = Inflate(png);
    // libpng's adaptive choice: more than one filter type over this frame's rows.
    if (level > 0) {
      EXPECT_GT(FilterTypes(s).size(), 1u);
    }
    EXPECT_EQ(ZlibLevelClass(s), level <= 1 ? 0 : level <= 5 ? 1 : level == 6 ? 2 : 3);
    EXPECT_EQ(DecodeRgb(png), frame.rgb);
  }
  EXPECT_DEATH(EncodePng(frame, 10), "compression");
}

TEST(Writer, OptionParsersAcceptTheDocumentedValuesOnly) {
  EXPECT_EQ(ParsePngCompression("fast"), WriteOptions::kPngFast);
  EXPECT_EQ(ParsePngCompression("0"), 0);
  EXPECT_EQ(ParsePngCompression("9"), 9);
  for (const char* bad : {"", "10", "-1", "Fast", "1.0", " 1"}) {
    EXPECT_THROW(ParsePngCompression(bad), InputError) << bad;
  }
  EXPECT_EQ(ParseDepthCompression("zip"), WriteOptions::DepthCompression::kZip);
  EXPECT_EQ(ParseDepthCompression("none"), WriteOptions::DepthCompression::kNone);
  EXPECT_THROW(ParseDepthCompression("ZIP"), InputError);
  WriteOptions o;
  o.png_compression = -2;
  EXPECT_THROW(o.Check(), InputError);
  o.png_compression = 3;
  o.threads = -1;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(Writer, UncompressedDepthRoundTripsAndIsRaw) {
  const auto dir = testing::TestTempDir();
  const RenderedDatasetFrame& f = BusyFrame();
  WriteOptions zip;
  WriteOptions none;
  none.depth_compression = WriteOptions::DepthCompression::kNone;
  WriteFrame(dir / "zip", f.annotation, f.frame, zip);
  WriteFrame(dir / "none", f.annotation, f.frame, none);
  const size_t raw_bytes = sizeof(float) * f.frame.depth.size();
  const fs::path zf = dir / "zip" / "frames" / "000000.depth.exr";
  const fs::path nf = dir / "none" / "frames" / "000000.depth.exr";
  EXPECT_GT(fs::file_size(nf), raw_bytes);  // every float stored, plus header and offsets
  EXPECT_LT(fs::file_size(zf), raw_bytes);  // this frame's ground plane and background compress
  EXPECT_EQ(ReadExr(nf).Find("Z")->f, f.frame.depth);
  EXPECT_EQ(ReadExr(zf).Find("Z")->f, f.frame.depth);
  // Only the depth file differs, and the annotation's record of its CRC-32.
  for (const char* name : {"000000.png", "000000.id.exr"}) {
    EXPECT_EQ(ReadFileBytes(dir / "zip" / "frames" / name), ReadFileBytes(dir / "none" / "frames" / name))
        << name;
  }
  FrameAnnotation az = ReadFrameAnnotation(dir / "zip" / "frames" / "000000.json");
  FrameAnnotation an = ReadFrameAnnotation(dir / "none" / "frames" / "000000.json");
  EXPECT_NE(az.file_crc32.at("depth"), an.file_crc32.at("depth"));
  az.file_crc32.erase("depth");
  an.file_crc32.erase("depth");
  EXPECT_EQ(DumpJson(ToJson(az)), DumpJson(ToJson(an)));
}

TEST(Writer, ConcurrentWriterGivesTheSerialBytes) {
  const auto dir = testing::TestTempDir();
  const RenderedDatasetFrame& f = BusyFrame();
  WriteOptions serial;
  serial.threads = 1;
  serial.format = ExportFormat::kCenterPose;
  WriteOptions concurrent = serial;
  concurrent.threads = 4;
  WriteFrame(dir / "serial", f.annotation, f.frame, serial);
  WriteFrame(dir / "concurrent", f.annotation, f.frame, concurrent);
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir / "serial")) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), dir / "serial");
    EXPECT_EQ(ReadFileBytes(e.path()), ReadFileBytes(dir / "concurrent" / rel)) << rel;
    ++files;
  }
  EXPECT_EQ(files, 6);  // png, depth, id, json + centerpose png, json
}

TEST(Writer, AFailedFileLeavesTheFrameUnmarked) {
  const auto dir = testing::TestTempDir();
  const RenderedDatasetFrame& f = BusyFrame();
  // A folder where the depth file must go: its rename fails.
  fs::create_directories(dir / "frames" / "000000.depth.exr" / "blocker");
  WriteOptions o;
  o.threads = 2;
  EXPECT_THROW(WriteFrame(dir, f.annotation, f.frame, o), InputError);
  EXPECT_FALSE(fs::exists(dir / "frames" / "000000.json"));  // the frame is not marked complete
}

}  // namespace
}  // namespace cpsim::sim
