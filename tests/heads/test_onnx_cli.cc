// `cpsim infer --heads onnx:` takes the network input size from the model
// (pipeline/heads/onnx_graph.h), through the real binary: the committed mug
// model (declared 1x3x256x192) without --input-size gives the same bytes as
// with --input-size 192x256.
#include <gtest/gtest.h>

#include "tests/reliability/fixture.h"

namespace cpsim::reliability {
namespace {

TEST(OnnxCli, MugModelRunsAtItsDeclaredSizeWithoutTheOption) {
  const fs::path dir = fs::temp_directory_path() / "cpsim_tests" / ("onnx_cli." + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string mug = std::string(CPSIM_SOURCE_DIR) + "/assets/models/mug.onnx";
  ASSERT_TRUE(RunOk({"render", "--scene", "mug", "--frames", "2", "--out", "ds", "--progress", "none"}, dir));
  const std::vector<std::string> infer = {"infer",       "--data",     "ds",          "--heads",
                                          "onnx:" + mug, "--strategy", "displacement"};
  std::vector<std::string> a = infer, b = infer;
  a.insert(a.end(), {"--out", "auto"});
  b.insert(b.end(), {"--out", "given", "--input-size", "192x256"});
  ASSERT_TRUE(RunOk(a, dir));
  ASSERT_TRUE(RunOk(b, dir));
  const std::string pa = ReadText(dir / "auto/predictions.jsonl");
  EXPECT_EQ(pa, ReadText(dir / "given/predictions.jsonl"));
  EXPECT_EQ(ReadText(dir / "auto/meta.json"), ReadText(dir / "given/meta.json"));
  // The mug model finds the mug: the comparison is not between two empty files.
  EXPECT_NE(pa.find("\"category\":\"mug\""), std::string::npos) << pa.substr(0, 300);
  const OJson meta = ReadJson(dir / "auto/meta.json");
  EXPECT_EQ(meta["info"]["input_size"], OJson::array({192, 256})) << meta.dump().substr(0, 400);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace cpsim::reliability
