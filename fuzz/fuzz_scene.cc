// libFuzzer target: the scene-file parser ParseScene (sim/scene/scene_spec.h),
// with builtin assets only (no base folder: a relative asset path is an error).
// Property on accepted input: the resolved scene (ResolvedSceneYaml) parses to a
// SceneSpec equal to the first one, as scene_spec.h promises.
#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "sim/scene/scene_spec.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  if (size > 64 * 1024) return 0;  // scene files are small; keep the run fast
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz.yaml";
  cpsim::fuzz::ExpectAcceptOrInputError(source, [&] {
    const cpsim::sim::SceneSpec spec = cpsim::sim::ParseScene(text, source);
    const std::string resolved = cpsim::sim::ResolvedSceneYaml(spec);
    cpsim::sim::SceneSpec again;
    try {
      again = cpsim::sim::ParseScene(resolved, "resolved.yaml");
    } catch (const cpsim::InputError& e) {
      cpsim::fuzz::Finding(std::string("the resolved scene of an accepted scene is rejected: ") + e.what());
    }
    if (!(again == spec)) cpsim::fuzz::Finding("the resolved scene parses to a different SceneSpec");
  });
  return 0;
}
