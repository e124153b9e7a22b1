// Error channels (docs/reliability.md, "Bad input"):
//  - a broken invariant is a bug: CPSIM_CHECK aborts with file:line and a message;
//  - bad input is an InputError carrying where (file, line or key) and what was
//    expected; the CLI prints its what() as one line and exits with code 2;
//  - an expected failure (PnP with too few points, nothing detected) is a
//    returned result, never an exception.
#pragma once

#include <stdexcept>
#include <string>

namespace cpsim {

// Bad input from a user file, option or argument.
// what() is "<source>:<location>: expected <expectation>" (location may be empty),
// for example "scenes/mug.yaml:12 (key 'object.handle.radius'): expected a number in [0.001, 1]".
class InputError : public std::runtime_error {
 public:
  InputError(std::string source, std::string location, std::string expectation);

  const std::string& source() const { return source_; }
  const std::string& location() const { return location_; }
  const std::string& expectation() const { return expectation_; }

 private:
  std::string source_;
  std::string location_;
  std::string expectation_;
};

// Aborts the program: a bug in cpsim, not a user error.
[[noreturn]] void CheckFailed(const char* file, int line, const char* condition, const std::string& message);

}  // namespace cpsim

#define CPSIM_CHECK(condition, message)                                \
  do {                                                                 \
    if (!(condition)) {                                                \
      ::cpsim::CheckFailed(__FILE__, __LINE__, #condition, (message)); \
    }                                                                  \
  } while (false)
