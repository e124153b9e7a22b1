// A small valid dataset, made once per test process with the real binary, that
// the reliability tests copy and corrupt (docs/reliability.md):
//   <root>/tiny.yaml   a 96x128 mug scene (1 sample per pixel, at most 1 distractor)
//   <root>/ds/         `cpsim render --scene tiny.yaml --frames 3 --seed 3`
//   <root>/pred/       `cpsim infer --heads oracle`
//   <root>/heads/      `cpsim infer --heads synthetic:typical --dump-heads heads` (.npy heads)
// <root> is unique per process (ctest runs tests in parallel).
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/reliability/cli_runner.h"

namespace cpsim::reliability {

inline constexpr char kTinyScene[] =
    "version: 1\n"
    "category: mug\n"
    "seed: 3\n"
    "image: {width: 96, height: 128}\n"
    "distractors: {count: [0, 1]}\n"
    "render: {samples_per_pixel: 1}\n";

struct Fixture {
  fs::path root;
  fs::path scene() const { return root / "tiny.yaml"; }
  fs::path ds() const { return root / "ds"; }
  fs::path pred() const { return root / "pred"; }
  fs::path heads() const { return root / "heads"; }
};

// Runs cpsim and fails the current test (fatally for the caller via the return) if it does not exit 0.
inline ::testing::AssertionResult RunOk(const std::vector<std::string>& args, const fs::path& cwd = {},
                                        ChildOutput* out = nullptr) {
  ChildSpec spec;
  spec.args = args;
  spec.cwd = cwd;
  const ChildOutput o = RunCpsim(spec);
  if (out != nullptr) *out = o;
  if (o.exit_code == 0) return ::testing::AssertionSuccess();
  std::string cmd = "cpsim";
  for (const auto& a : args) cmd += " " + a;
  return ::testing::AssertionFailure() << cmd << ": " << o.Describe();
}

// Builds the fixture once per process.
inline const Fixture& GetFixture() {
  static const Fixture f = [] {
    Fixture x;
    x.root =
        fs::temp_directory_path() / "cpsim_tests" / ("reliability_fixture." + std::to_string(::getpid()));
    fs::remove_all(x.root);
    fs::create_directories(x.root);
    WriteText(x.scene(), kTinyScene);
    const bool ok =
        RunOk({"render", "--scene", "tiny.yaml", "--frames", "3", "--out", "ds", "--progress", "none"},
              x.root) &&
        RunOk({"infer", "--data", "ds", "--heads", "oracle", "--out", "pred"}, x.root) &&
        RunOk({"infer", "--data", "ds", "--heads", "synthetic:typical", "--out", "pred_synthetic",
               "--dump-heads", "heads"},
              x.root);
    if (!ok) {
      ADD_FAILURE() << "could not build the reliability fixture in " << x.root;
    }
    return x;
  }();
  return f;
}

using OJson = nlohmann::ordered_json;

inline OJson ReadJson(const fs::path& file) { return OJson::parse(ReadText(file)); }
inline void WriteJson(const fs::path& file, const OJson& j) { WriteText(file, j.dump(1) + "\n"); }

// Edits one JSON file in place.
template <typename Fn>
void EditJson(const fs::path& file, Fn&& fn) {
  OJson j = ReadJson(file);
  fn(j);
  WriteJson(file, j);
}

// Edits line `line_index` (0-based) of a JSON-lines file in place.
template <typename Fn>
void EditJsonLine(const fs::path& file, size_t line_index, Fn&& fn) {
  std::istringstream in(ReadText(file));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  OJson j = OJson::parse(lines.at(line_index));
  fn(j);
  lines[line_index] = j.dump();
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  WriteText(file, text);
}

// The path of the first non-finite number in a JSON document ("" if none).
// (nlohmann cannot parse NaN/Inf literals, and writes them as null: see NullPaths.)
inline std::string FirstNonFinite(const OJson& j, const std::string& path = "") {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return path;
  if (j.is_array() || j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string p = j.is_array() ? path + "[" + std::to_string(std::distance(j.begin(), it)) + "]"
                                         : path + "." + it.key();
      const std::string bad = FirstNonFinite(*it, p);
      if (!bad.empty()) return bad;
    }
  }
  return "";
}

// Paths of every null value (cpsim writes null only for a defined "n/a", and
// nlohmann would write a NaN or infinity as null: callers check which are expected).
inline void NullPaths(const OJson& j, std::vector<std::string>* out, const std::string& path = "") {
  if (j.is_null()) out->push_back(path);
  if (j.is_array() || j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string p = j.is_array() ? path + "[" + std::to_string(std::distance(j.begin(), it)) + "]"
                                         : path + "." + it.key();
      NullPaths(*it, out, p);
    }
  }
}

// True iff `text` contains a NaN or infinity spelled as text ("nan", "inf", "NaN", "Infinity").
inline bool HasNonFiniteText(const std::string& text) {
  static const char* kWords[] = {"nan", "NaN", "NAN", "inf", "Inf", "INF", "Infinity"};
  for (const char* w : kWords) {
    size_t pos = 0;
    while ((pos = text.find(w, pos)) != std::string::npos) {
      const size_t end = pos + std::string(w).size();
      const bool left = pos == 0 || !std::isalpha(static_cast<unsigned char>(text[pos - 1]));
      const bool right = end >= text.size() || !std::isalpha(static_cast<unsigned char>(text[end]));
      if (left && right) return true;
      pos = end;
    }
  }
  return false;
}

// .npy (version 1.0, '<f4', C order) bytes of a (c, h, w) tensor, as numpy.save writes them.
inline std::string NpyBytes(int c, int h, int w, const std::vector<float>& values) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(c) + ", " +
                       std::to_string(h) + ", " + std::to_string(w) + "), }";
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>(header.size() >> 8));
  out += header;
  const size_t base = out.size();
  out.resize(base + 4 * values.size());
  std::memcpy(&out[base], values.data(), 4 * values.size());  // little-endian host (x86-64)
  return out;
}

}  // namespace cpsim::reliability
