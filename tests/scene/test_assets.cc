// Assets (sim/scene/assets.h, tools/make_assets.cc): decoders, the builtin
// assets, the embedding, and the generator's determinism.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "sim/scene/assets.h"
#include "sim/scene/geometry.h"
#include "tests/testing/matchers.h"

namespace cpsim::sim {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(Assets, SrgbDecode) {
  EXPECT_DOUBLE_EQ(SrgbDecode(0.0), 0.0);
  EXPECT_DOUBLE_EQ(SrgbDecode(1.0), 1.0);
  EXPECT_NEAR(SrgbDecode(0.04045), 0.04045 / 12.92, 1e-12);  // the linear segment's end
  EXPECT_NEAR(SrgbDecode(0.5), 0.21404114, 1e-8);            // IEC 61966-2-1
  // Continuous at the junction of the two pieces.
  EXPECT_NEAR(SrgbDecode(0.04045 - 1e-9), SrgbDecode(0.04045 + 1e-9), 1e-8);
}

TEST(Assets, DecodeImageChannelsAndDepths) {
  // 8-bit BGR as OpenCV stores it: pixel 0 pure red, pixel 1 mid grey.
  cv::Mat img(1, 2, CV_8UC3);
  img.at<cv::Vec3b>(0, 0) = cv::Vec3b(0, 0, 255);
  img.at<cv::Vec3b>(0, 1) = cv::Vec3b(128, 128, 128);
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", img, png));
  auto decoded = DecodeImage(png.data(), png.size(), "test.png");
  ASSERT_EQ(decoded->width, 2);
  ASSERT_EQ(decoded->height, 1);
  EXPECT_EQ(decoded->rgb[0], 1.0f);
  EXPECT_EQ(decoded->rgb[1], 0.0f);
  EXPECT_EQ(decoded->rgb[2], 0.0f);
  EXPECT_NEAR(decoded->rgb[3], SrgbDecode(128.0 / 255.0), 1e-6);
  // 16-bit grey with alpha dropped.
  cv::Mat grey16(1, 1, CV_16UC1, cv::Scalar(65535));
  ASSERT_TRUE(cv::imencode(".png", grey16, png));
  decoded = DecodeImage(png.data(), png.size(), "grey16.png");
  EXPECT_NEAR(decoded->rgb[0], 1.0, 1e-6);
  EXPECT_NEAR(decoded->rgb[2], 1.0, 1e-6);
  cv::Mat rgba(1, 1, CV_8UC4, cv::Scalar(0, 255, 0, 10));  // BGRA green, nearly transparent
  ASSERT_TRUE(cv::imencode(".png", rgba, png));
  decoded = DecodeImage(png.data(), png.size(), "rgba.png");
  EXPECT_EQ(decoded->rgb[1], 1.0f);
  const std::string junk = "not an image";
  EXPECT_THROW(DecodeImage(junk.data(), junk.size(), "junk.png"), InputError);
  EXPECT_THROW(DecodeImage(junk.data(), 0, "empty.png"), InputError);
}

TEST(Assets, DecodeExrAgainstCoreWriter) {
  const fs::path dir = cpsim::testing::TestTempDir();
  ExrImage image;
  image.width = 3;
  image.height = 2;
  for (const char* name : {"R", "G", "B"}) {
    ExrChannel c;
    c.name = name;
    for (int i = 0; i < 6; ++i) c.f.push_back(static_cast<float>(i + 10 * (name[0] - 'A')) * 0.25f);
    image.channels.push_back(c);
  }
  WriteExr(dir / "env.exr", image);
  const std::string bytes = ReadBytes(dir / "env.exr");
  auto decoded = DecodeExrRgb(bytes.data(), bytes.size(), "env.exr");
  ASSERT_EQ(decoded->width, 3);
  ASSERT_EQ(decoded->height, 2);
  for (int i = 0; i < 6; ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(decoded->rgb[static_cast<size_t>(3 * i + c)],
                image.channels[static_cast<size_t>(c)].f[static_cast<size_t>(i)]);
    }
  }
  // A map without a G channel, a negative radiance, and garbage are InputErrors.
  image.channels.erase(image.channels.begin() + 1);
  WriteExr(dir / "rb.exr", image);
  const std::string rb = ReadBytes(dir / "rb.exr");
  EXPECT_THROW(DecodeExrRgb(rb.data(), rb.size(), "rb.exr"), InputError);
  image = ExrImage{1, 1, {}};
  for (const char* name : {"R", "G", "B"})
    image.channels.push_back(ExrChannel{name, ExrChannel::Type::kFloat, {-1.0f}, {}});
  WriteExr(dir / "neg.exr", image);
  const std::string neg = ReadBytes(dir / "neg.exr");
  EXPECT_THROW(DecodeExrRgb(neg.data(), neg.size(), "neg.exr"), InputError);
  EXPECT_THROW(DecodeExrRgb(bytes.data(), bytes.size() / 2, "truncated.exr"), InputError);
}

// The sky map: the brightest pixel is the sun, in the direction the generator
// placed it, under the renderer's convention u = atan2(x, -z) / 2pi + 1/2,
// v = (pi/2 - elevation) / pi; the sky is blue at the zenith and the ground darker.
TEST(Assets, SkyMapFollowsTheEquirectangularConvention) {
  const ResolvedAsset a = ResolveAsset("sky.exr", {}, "test", "");
  const auto sky = LoadEnvironmentAsset(a, "test", "");
  ASSERT_EQ(sky->width, 512);
  ASSERT_EQ(sky->height, 256);
  int best = 0;
  for (int i = 1; i < sky->width * sky->height; ++i) {
    if (sky->rgb[static_cast<size_t>(3 * i)] > sky->rgb[static_cast<size_t>(3 * best)]) best = i;
  }
  const double u = (best % sky->width + 0.5) / sky->width, v = (best / sky->width + 0.5) / sky->height;
  const double phi = 2 * std::numbers::pi * (u - 0.5), el = std::numbers::pi / 2 - std::numbers::pi * v;
  const Vec3 d(std::cos(el) * std::sin(phi), std::sin(el), -std::cos(el) * std::cos(phi));
  const Vec3 sun = Vec3(0.55, 0.62, -0.56).normalized();
  EXPECT_LT(std::acos(std::min(1.0, d.dot(sun))), 3.5 * std::numbers::pi / 180);  // within the 3-degree disc
  EXPECT_GT(sky->rgb[static_cast<size_t>(3 * best)], 20.0f);
  const float* zenith = &sky->rgb[0];
  EXPECT_GT(zenith[2], zenith[0]);
  const float* nadir = &sky->rgb[static_cast<size_t>(3 * (sky->width * (sky->height - 1)))];
  EXPECT_LT(nadir[0] + nadir[1] + nadir[2], 0.5f * (zenith[0] + zenith[1] + zenith[2]));
}

TEST(Assets, DecodeMeshGroupsAndTriangulation) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\n"
      "g first\nf 1 2 3 4\n"
      "g second\nf 1 2 5\n";
  auto mesh = DecodeMesh(obj.data(), obj.size(), "obj", "test.obj");
  ASSERT_EQ(mesh->parts.size(), 2u);
  EXPECT_EQ(mesh->parts[0].name, "first");
  EXPECT_EQ(mesh->parts[0].mesh->triangles.size(), 2u);  // the quad, triangulated
  EXPECT_EQ(mesh->parts[1].name, "second");
  EXPECT_EQ(mesh->parts[1].mesh->triangles.size(), 1u);
  const std::string bad = "this is not a mesh";
  EXPECT_THROW(DecodeMesh(bad.data(), bad.size(), "obj", "bad.obj"), InputError);
}

TEST(Assets, BuiltinShoeMesh) {
  const auto shoe = LoadMeshAsset(ResolveAsset("shoe.obj", {}, "test", ""), "test", "");
  EXPECT_EQ(shoe->name, "builtin:shoe.obj");
  ASSERT_EQ(shoe->parts.size(), 4u);
  Aabb bounds;
  std::size_t triangles = 0;
  for (const auto& part : shoe->parts) {
    const TriangleMesh& m = *part.mesh;
    EXPECT_EQ(m.normals.size(), m.positions.size()) << part.name;
    EXPECT_EQ(m.uvs.size(), m.positions.size()) << part.name;
    for (const auto& n : m.normals) EXPECT_NEAR(n.norm(), 1.0, 1e-3);
    for (const auto& p : m.positions) bounds.Extend(p.cast<double>());
    triangles += m.triangles.size();
  }
  // Generated 0.28 m long from heel (z = 0) to toe, on the ground (y = 0).
  EXPECT_NEAR(bounds.min.z(), 0.0, 1e-5);
  EXPECT_NEAR(bounds.max.z(), 0.28, 1e-5);
  EXPECT_NEAR(bounds.min.y(), 0.0, 1e-5);
  EXPECT_NEAR(bounds.min.x(), -bounds.max.x(), 1e-5);  // symmetric about x = 0
  EXPECT_GT(triangles, 1000u);
}

TEST(Assets, EmbeddedFilesAreTheSourceFiles) {
  std::vector<std::string> expected = {"assets/fabric.png", "assets/label.png",  "assets/shoe.obj",
                                       "assets/sky.exr",    "assets/studio.exr", "assets/wood.png"};
  for (const std::string& c : CategoryNames()) expected.push_back("scenes/" + c + ".yaml");
  std::sort(expected.begin(), expected.end());
  std::vector<std::string> paths;
  for (const EmbeddedFile& f : EmbeddedFiles()) {
    paths.emplace_back(f.path);
    EXPECT_EQ(std::string(f.Text()), ReadBytes(fs::path(CPSIM_SOURCE_DIR) / f.path))
        << f.path << " is stale: rebuild";
  }
  EXPECT_EQ(paths, expected);
  EXPECT_EQ(FindEmbeddedFile("assets/none.png"), nullptr);
}

TEST(Assets, ResolutionOrder) {
  EXPECT_EQ(ResolveAsset("builtin:wood.png", {}, "s", "k").reference, "builtin:wood.png");
  EXPECT_EQ(ResolveAsset("wood.png", {}, "s", "k").reference, "builtin:wood.png");
  EXPECT_THROW(ResolveAsset("builtin:missing.png", {}, "s", "k"), InputError);
  EXPECT_THROW(ResolveAsset("/no/such/file.png", {}, "s", "k"), InputError);
  EXPECT_THROW(ResolveAsset("", {}, "s", "k"), InputError);
  try {
    ResolveAsset("missing.png", "/tmp", "scene.yaml", "12:3 (key 'materials.images[0]')");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("scene.yaml:12:3 (key 'materials.images[0]'): ", 0), 0u)
        << e.what();
  }
}

// tools/make_assets writes the committed assets byte for byte (deterministic,
// and assets/ is up to date), and the assets stay well under 2 MB.
TEST(Assets, GeneratorReproducesTheCommittedAssets) {
  const fs::path dir = cpsim::testing::TestTempDir();
  const fs::path tool = fs::path(CPSIM_BINARY_DIR) / "make_assets";
  ASSERT_TRUE(fs::exists(tool)) << tool;
  const std::string cmd = "'" + tool.string() + "' --out '" + dir.string() + "' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::uintmax_t total = 0;
  int files = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(CPSIM_SOURCE_DIR) / "assets")) {
    if (!entry.is_regular_file()) continue;  // assets/models/: trained networks (docs/training.md)
    const std::string name = entry.path().filename().string();
    total += entry.file_size();
    ++files;
    ASSERT_TRUE(fs::exists(dir / name)) << name;
    EXPECT_TRUE(ReadBytes(dir / name) == ReadBytes(entry.path())) << name << " differs: run make_assets";
  }
  EXPECT_EQ(files, 6);
  EXPECT_LT(total, 1u << 20);
}

}  // namespace
}  // namespace cpsim::sim
