// cpsim's version: the VERSION of the top-level project() in CMakeLists.txt,
// the one place it is written (compiled into version.cc as CPSIM_VERSION).
#pragma once

namespace cpsim {

// "MAJOR.MINOR.PATCH", e.g. written into reports and printed by `cpsim --version`.
extern const char* const kCpsimVersion;

}  // namespace cpsim
