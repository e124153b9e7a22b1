// The network input size of an ONNX model from its declared input shape
// (pipeline/heads/onnx_graph.h): the committed mug model, the models of
// tests/data/onnx/make_input_size_models.py, and malformed files.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/heads/onnx_graph.h"
#include "pipeline/heads/onnx_model.h"

namespace cpsim {
namespace {

namespace fs = std::filesystem;
const fs::path kSource = CPSIM_SOURCE_DIR;
const fs::path kModels = kSource / "tests" / "data" / "onnx";
const fs::path kMug = kSource / "assets" / "models" / "mug.onnx";

std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

fs::path TempFile(const std::string& name, const std::string& bytes) {
  const fs::path dir = fs::temp_directory_path() / ("cpsim_onnx_input_size." + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << bytes;
  return dir / name;
}

TEST(OnnxInputSize, MugModelIsRead192x256) {
  const OnnxGraphInfo g = ReadOnnxGraphInfo(kMug);
  ASSERT_EQ(g.inputs.size(), 1u);
  EXPECT_EQ(g.inputs[0].name, "input");
  EXPECT_EQ(g.inputs[0].ShapeString(), "1x3x256x192");
  ASSERT_EQ(g.outputs.size(), 7u);
  const char* names[] = {"hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale"};
  for (size_t i = 0; i < 7; ++i) EXPECT_EQ(g.outputs[i].name, names[i]);
  const auto size = DeclaredInputSize(g, kMug);
  ASSERT_TRUE(size.has_value());
  EXPECT_EQ(size->width, 192);
  EXPECT_EQ(size->height, 256);
  EXPECT_EQ(size->ToString(), "192x256");
}

TEST(OnnxInputSize, FixedAndDynamicGeneratedModels) {
  const fs::path fixed = kModels / "fixed_64x96.onnx";
  const auto f = DeclaredInputSize(ReadOnnxGraphInfo(fixed), fixed);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->width, 64);  // declared 1x3x96x64: N C H W
  EXPECT_EQ(f->height, 96);

  const fs::path dynamic = kModels / "dynamic_hw.onnx";
  const OnnxGraphInfo d = ReadOnnxGraphInfo(dynamic);
  // A dim_param is shown by its name, a dim_value 0 as "?".
  EXPECT_EQ(d.inputs[0].ShapeString(), "Nx3xHx?");
  EXPECT_FALSE(DeclaredInputSize(d, dynamic).has_value());
  const fs::path probe = kModels / "letterbox_probe.onnx";
  EXPECT_FALSE(DeclaredInputSize(ReadOnnxGraphInfo(probe), probe).has_value());
}

TEST(OnnxInputSize, ResolveAgainstTheOption) {
  const fs::path fixed = kModels / "fixed_64x96.onnx";
  EXPECT_EQ(ResolveOnnxInputSize(fixed, std::nullopt), (NetworkInputSize{64, 96}));
  EXPECT_EQ(ResolveOnnxInputSize(fixed, NetworkInputSize{64, 96}), (NetworkInputSize{64, 96}));
  const std::string conflict = ErrorOf([&] { ResolveOnnxInputSize(fixed, NetworkInputSize{96, 64}); });
  EXPECT_NE(conflict.find("--input-size"), std::string::npos) << conflict;
  EXPECT_NE(conflict.find("fixed_64x96.onnx"), std::string::npos) << conflict;
  EXPECT_NE(conflict.find("declares, 64x96"), std::string::npos) << conflict;
  EXPECT_NE(conflict.find("got 96x64"), std::string::npos) << conflict;

  const fs::path dynamic = kModels / "dynamic_hw.onnx";
  EXPECT_EQ(ResolveOnnxInputSize(dynamic, NetworkInputSize{320, 256}), (NetworkInputSize{320, 256}));
  const std::string missing = ErrorOf([&] { ResolveOnnxInputSize(dynamic, std::nullopt, "--size"); });
  EXPECT_EQ(missing.rfind("--size: ", 0), 0u) << missing;
  EXPECT_NE(missing.find("dynamic_hw.onnx"), std::string::npos) << missing;
  EXPECT_NE(missing.find("Nx3xHx?"), std::string::npos) << missing;
}

TEST(OnnxInputSize, ShapesCpsimCannotFeedAreRefused) {
  const std::string four =
      ErrorOf([&] { ResolveOnnxInputSize(kModels / "input_4_channels.onnx", std::nullopt); });
  EXPECT_NE(four.find("input_4_channels.onnx:input 'input'"), std::string::npos) << four;
  EXPECT_NE(four.find("3 colour channels"), std::string::npos) << four;
  EXPECT_NE(four.find("1x4x64x64"), std::string::npos) << four;
  const std::string side =
      ErrorOf([&] { ResolveOnnxInputSize(kModels / "input_side_100.onnx", std::nullopt); });
  EXPECT_NE(side.find("multiples of 32"), std::string::npos) << side;
  EXPECT_NE(side.find("1x3x100x100"), std::string::npos) << side;
}

TEST(OnnxInputSize, MalformedFilesAreOneClearError) {
  const std::string mug = ReadFileBytes(kMug, kMaxModelBytes);
  // Cut inside the weights, inside the graph's header, after one byte; garbage; empty.
  for (const size_t keep : {mug.size() / 2, size_t{300}, size_t{40}, size_t{1}}) {
    SCOPED_TRACE(keep);
    const fs::path f = TempFile("cut.onnx", mug.substr(0, keep));
    const std::string e = ErrorOf([&] { ReadOnnxGraphInfo(f); });
    EXPECT_NE(e.find("cut.onnx"), std::string::npos) << e;
    EXPECT_NE(e.find("ONNX"), std::string::npos) << e;
  }
  std::string garbage(4096, '\0');
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<char>((i * 2654435761u) >> 13);
  const fs::path g = TempFile("garbage.onnx", garbage);
  EXPECT_NE(ErrorOf([&] { ReadOnnxGraphInfo(g); }).find("garbage.onnx: expected an ONNX model"),
            std::string::npos);
  const fs::path e = TempFile("empty.onnx", "");
  EXPECT_NE(ErrorOf([&] {
              ReadOnnxGraphInfo(e);
            }).find("empty.onnx: expected an ONNX model (the file holds no graph)"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadOnnxGraphInfo(kModels / "no_such.onnx"); }).find("no such file"),
            std::string::npos);
}

TEST(OnnxInputSize, HeadModelRunsOnlyAtTheDeclaredSize) {
  OnnxModelOptions o;
  o.model = kModels / "fixed_64x96.onnx";
  const std::string e = ErrorOf([&] { OnnxHeadModel m(o); });  // options at the default 512x512
  EXPECT_NE(e.find("fixed_64x96.onnx:input 'input'"), std::string::npos) << e;
  EXPECT_NE(e.find("64x96"), std::string::npos) << e;
  EXPECT_NE(e.find("got 512x512"), std::string::npos) << e;
  o.input_width = 64;
  o.input_height = 96;
  const OnnxHeadModel model(o);
  const cv::Mat image(120, 80, CV_8UC3, cv::Scalar(255, 255, 255));
  const Heads h = model.Run(image);
  EXPECT_EQ(h.grid_width(), 16);
  EXPECT_EQ(h.grid_height(), 24);
  // hm = sigmoid(sum of the 3 pooled, normalised white channels) where the image lies.
  const double white = (1 - 0.408) / 0.289 + (1 - 0.447) / 0.274 + (1 - 0.470) / 0.278;
  EXPECT_NEAR(h.hm.at(0, 12, 8), 1.0 / (1.0 + std::exp(-white)), 1e-5);

  // dim_value 0 and a dim_param: OpenCV runs it at the size asked for.
  OnnxModelOptions d;
  d.model = kModels / "dynamic_hw.onnx";
  d.input_width = 96;
  d.input_height = 64;
  const Heads hd = OnnxHeadModel(d).Run(image);
  EXPECT_EQ(hd.grid_width(), 24);
  EXPECT_EQ(hd.grid_height(), 16);
}

}  // namespace
}  // namespace cpsim
