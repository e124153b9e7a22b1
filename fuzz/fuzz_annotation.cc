// libFuzzer target: the frame-annotation reader, from bytes: the JSON text as
// cpsim parses it (ParseJsonLine, the InputError-wrapping nlohmann parser) then
// FrameAnnotationFromJson (pipeline/core/annotation.h).
// Property on accepted input: writing the annotation (ToJson) and reading it
// back gives the same document (DumpJson bytes equal).
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "pipeline/core/annotation.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz.json";
  cpsim::fuzz::ExpectAcceptOrInputError(source, [&] {
    const cpsim::Json j = cpsim::ParseJsonLine(text, source, 1);
    const cpsim::FrameAnnotation f = cpsim::FrameAnnotationFromJson(j, cpsim::JsonPath(source));
    const std::string once = cpsim::DumpJson(cpsim::ToJson(f));
    const cpsim::FrameAnnotation g =
        cpsim::FrameAnnotationFromJson(cpsim::Json::parse(once), cpsim::JsonPath("round trip"));
    const std::string twice = cpsim::DumpJson(cpsim::ToJson(g));
    if (twice != once) {
      cpsim::fuzz::Finding("annotation write/read round trip differs " +
                           cpsim::fuzz::FirstDifference(once, twice));
    }
  });
  return 0;
}
