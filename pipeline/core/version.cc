#include "pipeline/core/version.h"

#ifndef CPSIM_VERSION
#error "CPSIM_VERSION is defined by pipeline/core/CMakeLists.txt from project(cpsim VERSION ...)"
#endif

namespace cpsim {

const char* const kCpsimVersion = CPSIM_VERSION;

}  // namespace cpsim
