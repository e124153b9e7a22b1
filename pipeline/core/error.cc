#include "pipeline/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace cpsim {
namespace {
std::string Compose(const std::string& source, const std::string& location, const std::string& expectation) {
  std::string out = source.empty() ? std::string("<input>") : source;
  if (!location.empty()) out += ":" + location;
  out += ": " + expectation;
  // One line of text, always: the CLI prints what() verbatim. Line breaks and
  // tabs become spaces; other control bytes (raw bytes of a binary file quoted
  // in a message) become '?', so that nothing reaches the terminal as a control code.
  for (char& c : out) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n' || c == '\r' || c == '\t') {
      c = ' ';
    } else if (u < 0x20 || u == 0x7f) {
      c = '?';
    }
  }
  return out;
}
}  // namespace

InputError::InputError(std::string source, std::string location, std::string expectation)
    : std::runtime_error(Compose(source, location, expectation)),
      source_(std::move(source)),
      location_(std::move(location)),
      expectation_(std::move(expectation)) {}

void CheckFailed(const char* file, int line, const char* condition, const std::string& message) {
  std::fprintf(stderr, "cpsim: internal error at %s:%d: check '%s' failed: %s\n", file, line, condition,
               message.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace cpsim
