// Shared checks of the libFuzzer targets (docs/reliability.md, "Fuzzing").
//
// A target feeds its bytes to one reader. The reader may accept them or reject
// them with an InputError; anything else is a finding and aborts the run:
//  - any other exception escaping the reader (std::out_of_range, YAML::Exception,
//    nlohmann::json::exception, cv::Exception, std::bad_alloc, ...);
//  - an InputError whose what() does not start with the source name the target
//    passed (the message must name the file) or spans several lines;
//  - a round-trip mismatch on accepted input (each target states its property);
//  - a crash, hang (-timeout) or sanitizer report, caught by libFuzzer itself.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "pipeline/core/error.h"

namespace cpsim::fuzz {

[[noreturn]] inline void Finding(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

// "at byte N: '...a...' vs '...b...'" for the first difference of two texts.
inline std::string FirstDifference(const std::string& a, const std::string& b) {
  size_t i = 0;
  while (i < a.size() && i < b.size() && a[i] == b[i]) ++i;
  const size_t from = i < 60 ? 0 : i - 60;
  auto flat = [](std::string t) {
    for (char& c : t) {
      if (c == '\n') c = ' ';
    }
    return t;
  };
  return "at byte " + std::to_string(i) + ": '" + flat(a.substr(from, 120)) + "' vs '" +
         flat(b.substr(from, 120)) + "'";
}

// An InputError is the expected rejection: check that it names `source` and is one line.
inline void CheckInputError(const InputError& e, const std::string& source) {
  const std::string what = e.what();
  if (what.rfind(source, 0) != 0)
    Finding("InputError does not start with the source '" + source + "': " + what);
  if (what.find('\n') != std::string::npos || what.find('\r') != std::string::npos) {
    Finding("InputError spans several lines: " + what);
  }
  if (e.expectation().empty()) Finding("InputError without an expectation: " + what);
}

// Runs `fn`; an InputError is checked, anything else is a finding.
template <typename Fn>
void ExpectAcceptOrInputError(const std::string& source, Fn&& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    CheckInputError(e, source);
  } catch (const std::exception& e) {
    Finding(std::string("a non-InputError exception escaped: ") + e.what());
  } catch (...) {
    Finding("a non-std exception escaped");
  }
}

}  // namespace cpsim::fuzz
