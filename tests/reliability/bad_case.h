// The table-driven bad-input runner of the reliability tests
// (docs/reliability.md): each case copies the fixture (fixture.h) into its own
// folder, prepares one hostile thing, runs one command there (relative paths,
// as a user would type them) and checks the promises of docs/cli.md:
//   - exit code 2 and exactly one line on stderr, "cpsim <command>: error: ...",
//     naming the file (or option) and the location of the problem, nothing on
//     stdout, no "internal error" / uncaught-exception text;
//   - the case folder's bytes unchanged: no output left behind, an existing
//     output untouched, and no input (dataset, predictions, heads, scene) changed.
#pragma once

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "tests/reliability/fixture.h"

namespace cpsim::reliability {

enum class OutRule {
  kMustNotExist,  // the command's output must not exist afterwards
  kUnchanged,     // `out` existed before (made by prepare): same bytes afterwards
};

struct BadCase {
  std::string name;
  // Prepares the case folder `dir` (the fixture's tiny.yaml, ds/, pred/ and
  // heads/ are already copied there).
  std::function<void(const fs::path& dir)> prepare;
  std::vector<std::string> args;      // run in `dir`; the output is always "out"
  std::vector<std::string> mentions;  // substrings stderr must contain (file, key or line)
  OutRule rule = OutRule::kMustNotExist;
  std::string out = "out";  // the output path the rule applies to
};

inline void NoOp(const fs::path&) {}

// Writes `text` as dir/s.yaml.
inline std::function<void(const fs::path&)> Scene(const std::string& text) {
  return [text](const fs::path& dir) { WriteText(dir / "s.yaml", text); };
}

inline std::vector<std::string> RenderScene() {
  return {"render", "--scene", "s.yaml", "--frames", "1", "--out", "out"};
}

inline constexpr char kFrame[] = "ds/frames/000001.json";

inline std::function<void(const fs::path&)> EditFrame(std::function<void(OJson&)> fn) {
  return [fn](const fs::path& dir) { EditJson(dir / kFrame, fn); };
}

inline std::function<void(const fs::path&)> EditPrediction(size_t line, std::function<void(OJson&)> fn) {
  return [line, fn](const fs::path& dir) { EditJsonLine(dir / "pred/predictions.jsonl", line, fn); };
}

inline std::function<void(const fs::path&)> Truncate(const std::string& file, double keep_fraction) {
  return [file, keep_fraction](const fs::path& dir) {
    const std::string text = ReadText(dir / file);
    WriteText(dir / file, text.substr(0, static_cast<size_t>(text.size() * keep_fraction)));
  };
}

inline std::function<void(const fs::path&)> Replace(const std::string& file, const std::string& from,
                                                    const std::string& to) {
  return [file, from, to](const fs::path& dir) {
    if (!ReplaceInFile(dir / file, from, to)) ADD_FAILURE() << "'" << from << "' not in " << file;
  };
}

inline std::vector<std::string> InferOracle() {
  return {"infer", "--data", "ds", "--heads", "oracle", "--out", "out"};
}
inline std::vector<std::string> InferNpy() {
  return {"infer", "--data", "ds", "--heads", "npy:heads", "--out", "out"};
}
// The probe models' input size is dynamic, so it is given (512); a model that
// declares another size is refused.
inline std::vector<std::string> InferOnnx(const std::string& model) {
  return {"infer", "--data", "ds", "--heads", "onnx:" + model, "--input-size", "512", "--out", "out"};
}
inline std::vector<std::string> Eval() { return {"eval", "--data", "ds", "--pred", "pred", "--out", "out"}; }

// .npy bytes: a v1.0 header (padded like numpy) and `data`.
inline std::string Npy(const std::string& header_dict, const std::string& data) {
  std::string h = header_dict;
  const size_t total = 10 + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(h.size() & 0xff));
  out.push_back(static_cast<char>(h.size() >> 8));
  return out + h + data;
}

inline constexpr char kHm[] = "heads/tiny/000000/hm.npy";

// Replaces the data of heads/tiny/000000/<head>.npy by a (c, h, w) float32 tensor of `value`.
inline std::function<void(const fs::path&)> NpyOfShape(const std::string& head, int c, int h, int w,
                                                       float value) {
  return [=](const fs::path& dir) {
    std::string data(static_cast<size_t>(c) * h * w * 4, '\0');
    for (size_t k = 0; k < data.size() / 4; ++k) std::memcpy(&data[4 * k], &value, 4);
    WriteText(dir / ("heads/tiny/000000/" + head + ".npy"),
              Npy("{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(c) + ", " +
                      std::to_string(h) + ", " + std::to_string(w) + "), }",
                  data));
  };
}

inline std::string BadModel(const std::string& name) {
  return std::string(CPSIM_SOURCE_DIR) + "/tests/reliability/data/" + name;
}

// A model of tests/data/onnx/.
inline std::string Probe(const std::string& name) {
  return std::string(CPSIM_SOURCE_DIR) + "/tests/data/onnx/" + name;
}

// Objectron order -> DOPE order of the 8 corners (docs/formats.md): a classic mix-up.
inline void PermuteToDope(OJson& kps) {
  const int dope[8] = {8, 4, 2, 6, 7, 3, 1, 5};
  OJson out = OJson::array();
  out.push_back(kps[0]);
  for (int i : dope) out.push_back(kps[static_cast<size_t>(i)]);
  kps = out;
}

// Every entry under `root` (relative path) -> what it is: a regular file's
// size and digest, a symbolic link's target (never followed: a case may plant
// a link to /dev/zero or a loop), or the kind of a special file (a FIFO).
inline std::map<std::string, std::string> SnapshotTree(const fs::path& root) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(root, ec))) return out;
  for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::none, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const fs::path p = it->path();
    const std::string rel = fs::relative(p, root, ec).string();
    const fs::file_status st = fs::symlink_status(p, ec);
    if (fs::is_symlink(st)) {
      out[rel] = "link -> " + fs::read_symlink(p, ec).string();
    } else if (fs::is_regular_file(st)) {
      const std::string bytes = ReadText(p);
      out[rel] = "file " + std::to_string(bytes.size()) + " " + std::to_string(Fnv1a(bytes));
    } else if (fs::is_directory(st)) {
      out[rel] = "folder";
    } else {
      out[rel] = "special";
    }
  }
  return out;
}

inline std::string DiffSnapshots(const std::map<std::string, std::string>& a,
                                 const std::map<std::string, std::string>& b) {
  std::string d;
  for (const auto& [k, v] : a) {
    const auto it = b.find(k);
    if (it == b.end())
      d += "removed: " + k + "\n";
    else if (it->second != v)
      d += "changed: " + k + " (" + v + " -> " + it->second + ")\n";
  }
  for (const auto& [k, v] : b) {
    if (a.count(k) == 0) d += "added: " + k + "\n";
  }
  return d;
}

inline void RunCases(const std::vector<BadCase>& cases, const std::string& group) {
  const Fixture& fx = GetFixture();
  const fs::path base =
      fs::temp_directory_path() / "cpsim_tests" / ("reliability_bad." + std::to_string(::getpid())) / group;
  fs::remove_all(base);
  std::set<std::string> names;
  for (const BadCase& c : cases) {
    SCOPED_TRACE("case '" + c.name + "'");
    ASSERT_TRUE(names.insert(c.name).second) << "duplicate case name";
    const fs::path dir = base / c.name;
    fs::create_directories(dir);
    fs::copy_file(fx.scene(), dir / "tiny.yaml");
    CopyTree(fx.ds(), dir / "ds");
    CopyTree(fx.pred(), dir / "pred");
    CopyTree(fx.heads(), dir / "heads");
    c.prepare(dir);
    const TreeDigest before = DigestTree(dir / c.out);
    // Everything in the case folder (inputs and any existing output) must come out byte-identical.
    const auto snapshot = SnapshotTree(dir);
    if (c.rule == OutRule::kMustNotExist) {
      ASSERT_FALSE(fs::exists(dir / c.out)) << "the case's output exists before the run";
    } else {
      ASSERT_TRUE(fs::exists(dir / c.out)) << "a kUnchanged case must create its output first";
    }
    ChildSpec spec;
    spec.args = c.args;
    spec.cwd = dir;
    spec.timeout_s = 60;
    const ChildOutput o = RunCpsim(spec);
    // CPSIM_RELIABILITY_VERBOSE=1 prints every case's message (to review their wording).
    if (std::getenv("CPSIM_RELIABILITY_VERBOSE"))
      std::printf("[%s/%s] %s", group.c_str(), c.name.c_str(), o.err.c_str());
    EXPECT_EQ(o.exit_code, 2) << o.Describe();
    EXPECT_EQ(CountLines(o.err), 1u) << o.Describe();
    EXPECT_TRUE(!o.err.empty() && o.err.back() == '\n') << o.Describe();
    EXPECT_EQ(o.err.rfind("cpsim " + c.args[0] + ": error: ", 0), 0u) << o.Describe();
    for (const std::string& m : c.mentions)
      EXPECT_NE(o.err.find(m), std::string::npos) << "'" << m << "' not named: " << o.err;
    for (const char* bad :
         {"internal error", "terminate called", "what():", "Segmentation", "Aborted", "[json.exception"}) {
      EXPECT_EQ(o.err.find(bad), std::string::npos) << o.err;
    }
    EXPECT_TRUE(o.out.empty()) << "stdout: " << o.out;
    if (c.rule == OutRule::kMustNotExist) {
      EXPECT_FALSE(fs::exists(fs::symlink_status(dir / c.out))) << "partial output left in " << (dir / c.out);
    } else {
      EXPECT_EQ(DiffTrees(before, DigestTree(dir / c.out), "before", "after"), "")
          << "the existing output changed";
    }
    EXPECT_EQ(DiffSnapshots(snapshot, SnapshotTree(dir)), "")
        << "the case folder (inputs or outputs) changed";
  }
  std::error_code ec;
  if (!::testing::Test::HasFailure()) fs::remove_all(base, ec);
}

}  // namespace cpsim::reliability
