// libFuzzer target: the prediction readers (pipeline/core/prediction.h), through
// their production entry points on a prediction folder: the bytes are written as
// PRED/meta.json (ReadPredictionMeta) and as PRED/predictions.jsonl
// (ForEachPrediction -> ParseJsonLine -> FramePredictionFromJson, line by line).
// The folder lives in $CPSIM_FUZZ_TMP or /dev/shm (else /tmp), one per process.
// Property on accepted input: every frame written back (ToJson) and read again
// gives the same line, and accepted detections have a score in [0, 1].
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "fuzz/fuzz_util.h"
#include "pipeline/core/prediction.h"

namespace fs = std::filesystem;

namespace {

// Removed when the fuzzer exits normally (not after a crash: the folder then
// still holds the input). Never freed, so that the exit handler can use it.
const fs::path& Dir() {
  static const fs::path* dir = [] {
    const char* env = std::getenv("CPSIM_FUZZ_TMP");
    fs::path base =
        env ? fs::path(env) : (fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::path("/tmp"));
    auto* d = new fs::path(base / ("cpsim_fuzz_prediction." + std::to_string(::getpid())));
    fs::create_directories(*d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(Dir(), ec);
    });
    return d;
  }();
  return *dir;
}

void Write(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const fs::path dir = Dir();
  Write(dir / "meta.json", bytes);
  Write(dir / "predictions.jsonl", bytes);
  cpsim::fuzz::ExpectAcceptOrInputError(dir.string(), [&] { cpsim::ReadPredictionMeta(dir); });
  cpsim::fuzz::ExpectAcceptOrInputError(dir.string(), [&] {
    cpsim::ForEachPrediction(dir, [](cpsim::FramePrediction&& f) {
      for (const auto& o : f.objects) {
        if (!(o.score >= 0.0 && o.score <= 1.0)) cpsim::fuzz::Finding("accepted a score outside [0, 1]");
      }
      const std::string once = cpsim::ToJson(f).dump();
      const cpsim::FramePrediction g =
          cpsim::FramePredictionFromJson(cpsim::Json::parse(once), cpsim::JsonPath("round trip"));
      const std::string twice = cpsim::ToJson(g).dump();
      if (twice != once) {
        cpsim::fuzz::Finding("prediction write/read round trip differs " +
                             cpsim::fuzz::FirstDifference(once, twice));
      }
    });
  });
  return 0;
}
