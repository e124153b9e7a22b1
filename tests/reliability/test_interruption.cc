// Interruption (docs/reliability.md, item 4). Outputs are written under
// temporary names and renamed (pipeline/core/fs_util.h), so a process killed
// with SIGKILL at any moment leaves, under final names, only complete files:
// each equal to the file an uninterrupted run writes. Rerunning (render with
// --resume; run as is; infer/eval with --force) then gives exactly the bytes of
// an uninterrupted run. The kill moments are seeded: delay = U(0, 0.9 T) from
// cpsim::Rng(SeedFor(kKillSeed, "kill-delay", {trial})), T the measured time of
// the uninterrupted command, so a failure reproduces with the same trial.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "pipeline/core/image_file_check.h"
#include "pipeline/core/random.h"
#include "tests/reliability/fixture.h"

namespace cpsim::reliability {
namespace {

constexpr std::uint64_t kKillSeed = 20240607;

fs::path Base(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / "cpsim_tests" /
                     ("reliability_interruption." + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

bool IsTemp(const std::string& rel) { return rel.find(".tmp-") != std::string::npos; }

// A scene that takes long enough to render (tens of ms per frame) to be killed mid-way.
constexpr char kKillScene[] =
    "version: 1\n"
    "category: laptop\n"
    "seed: 9\n"
    "image: {width: 160, height: 120}\n"
    "distractors: {count: [1, 2]}\n"
    "render: {samples_per_pixel: 2}\n";

struct Reference {
  TreeDigest files;
  double seconds = 0;
};

// Runs `args` in `dir` uninterrupted; digests `out`.
Reference RunReference(const fs::path& dir, const std::vector<std::string>& args, const std::string& out) {
  Reference r;
  ChildOutput o;
  EXPECT_TRUE(RunOk(args, dir, &o));
  r.seconds = o.seconds;
  r.files = DigestTree(dir / out);
  EXPECT_FALSE(r.files.empty());
  return r;
}

// Starts `args` in `dir`, SIGKILLs it after `delay_s`; returns true if it was
// still running (really interrupted).
bool RunAndKill(const fs::path& dir, const std::vector<std::string>& args, double delay_s) {
  ChildSpec spec;
  spec.args = args;
  spec.cwd = dir;
  const pid_t pid = StartCpsim(spec, dir / "killed.stdout", dir / "killed.stderr");
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  int status = 0;
  const bool running = ::waitpid(pid, &status, WNOHANG) == 0;
  if (running) ::kill(pid, SIGKILL);
  ::waitpid(pid, &status, 0);
  if (running && WIFEXITED(status)) return false;  // it finished between the check and the kill
  return running;
}

// A dataset file in its form before the frame's images were rendered: the
// annotation naming no image file (and so no CRC-32), the manifest without "images" (cpsim run
// renders every frame without images first, then the frames its report shows
// with them: docs/formats.md, "Frames without images").
OJson WithoutImageNames(OJson j) {
  if (j.is_object() && j.contains("image") && j["image"].is_object()) {
    for (const char* key : {"rgb", "depth", "instance", "normals"}) j["image"][key] = "";
    j["image"].erase("crc32");  // no file, no CRC-32
  }
  if (j.is_object() && j.contains("extra") && j["extra"].is_object()) j["extra"].erase("images");
  return j;
}

// After a kill: every file under a final name equals the reference's; returns
// the number of such files. With both folders given, a dataset JSON file may
// also be the same file before its frame got its images (cpsim run's two
// passes): equal to the reference's once image names are left out.
int ExpectOnlyCompleteFiles(const TreeDigest& reference, const TreeDigest& after,
                            const fs::path& reference_dir = {}, const fs::path& after_dir = {}) {
  int complete = 0;
  for (const auto& [path, v] : after) {
    if (IsTemp(path)) continue;
    const auto it = reference.find(path);
    EXPECT_TRUE(it != reference.end()) << path << ": a file the uninterrupted run does not write";
    if (it != reference.end()) {
      const bool dataset_json =
          path.rfind("data/", 0) == 0 && path.size() > 5 && path.compare(path.size() - 5, 5, ".json") == 0;
      if (it->second != v && dataset_json && !reference_dir.empty()) {
        EXPECT_EQ(WithoutImageNames(OJson::parse(ReadText(reference_dir / path))),
                  WithoutImageNames(OJson::parse(ReadText(after_dir / path))))
            << path << ": a partial or different file under its final name";
      } else {
        EXPECT_EQ(it->second, v) << path << ": a partial or different file under its final name";
      }
      ++complete;
    }
  }
  return complete;
}

double KillDelay(int trial, double reference_seconds) {
  Rng rng(SeedFor(kKillSeed, "kill-delay", {static_cast<std::uint64_t>(trial)}));
  return rng.Uniform(0.0, 0.9 * reference_seconds);
}

TEST(Interruption, RenderKilledAtRandomMomentsResumesToTheSameBytes) {
  const fs::path base = Base("render");
  WriteText(base / "kill.yaml", kKillScene);
  const std::vector<std::string> args = {"render", "--scene", "../kill.yaml", "--frames", "10",
                                         "--out",  "out",     "--progress",   "none"};
  fs::create_directories(base / "reference");
  const Reference ref = RunReference(base / "reference", args, "out");
  ASSERT_GT(ref.files.size(), 30u);
  int interrupted = 0;
  const int trials = 6;
  for (int trial = 0; trial < trials; ++trial) {
    const double delay = KillDelay(trial, ref.seconds);
    SCOPED_TRACE("trial " + std::to_string(trial) + ", kill after " + std::to_string(delay) + " s of " +
                 std::to_string(ref.seconds));
    const fs::path dir = base / ("trial" + std::to_string(trial));
    fs::create_directories(dir);
    std::vector<std::string> a = args;
    a.insert(a.end(), {"--threads", trial % 2 ? "2" : "1"});
    if (RunAndKill(dir, a, delay)) ++interrupted;
    const TreeDigest after_kill = DigestTree(dir / "out");
    ExpectOnlyCompleteFiles(ref.files, after_kill);
    // A frame counts as complete iff its annotation exists; then all its files exist.
    for (const auto& [path, v] : after_kill) {
      if (IsTemp(path) || path.rfind("frames/", 0) != 0 || path.size() < 5 ||
          path.substr(path.size() - 5) != ".json") {
        continue;
      }
      const std::string stem = path.substr(0, path.size() - 5);
      for (const char* suffix : {".png", ".depth.exr", ".id.exr"}) {
        EXPECT_TRUE(after_kill.count(stem + suffix)) << path << " exists without " << stem << suffix;
      }
    }
    // Resume: exactly the uninterrupted run's files, no temporaries left.
    std::vector<std::string> resume = a;
    resume.push_back("--resume");
    if (!fs::exists(dir / "out/manifest.json")) {
      resume.pop_back();  // killed before the manifest: nothing to resume, the folder is new or empty
    }
    ASSERT_TRUE(RunOk(resume, dir));
    EXPECT_EQ(DiffTrees(ref.files, DigestTree(dir / "out"), "uninterrupted", "resumed"), "");
  }
  // The delays are drawn inside the command's duration: most trials must have interrupted it.
  EXPECT_GE(interrupted, trials / 2) << "too few trials interrupted the render";
  std::printf("render: %d of %d trials interrupted (uninterrupted run %.3f s)\n", interrupted, trials,
              ref.seconds);
}

TEST(Interruption, RunKilledThenRerunGivesTheSameBytes) {
  const fs::path base = Base("run");
  const std::vector<std::string> args = {"run",      "--out", "out",        "--categories", "mug,cup",
                                         "--frames", "2",     "--progress", "none"};
  fs::create_directories(base / "reference");
  const Reference ref = RunReference(base / "reference", args, "out");
  int interrupted = 0;
  for (int trial = 0; trial < 3; ++trial) {
    const double delay = KillDelay(100 + trial, ref.seconds);
    SCOPED_TRACE("trial " + std::to_string(trial) + ", kill after " + std::to_string(delay) + " s");
    const fs::path dir = base / ("trial" + std::to_string(trial));
    fs::create_directories(dir);
    if (RunAndKill(dir, args, delay)) ++interrupted;
    // Files of later stages may be missing; earlier ones are complete. (run
    // replaces its previous folder, so a rerun needs no flag.)
    ExpectOnlyCompleteFiles(ref.files, DigestTree(dir / "out"), base / "reference/out", dir / "out");
    ASSERT_TRUE(RunOk(args, dir));
    EXPECT_EQ(DiffTrees(ref.files, DigestTree(dir / "out"), "uninterrupted", "rerun"), "");
  }
  EXPECT_GE(interrupted, 1);
  std::printf("run: %d of 3 trials interrupted (uninterrupted run %.3f s)\n", interrupted, ref.seconds);
}

TEST(Interruption, InferAndEvalKilledLeaveOnlyCompleteFiles) {
  const Fixture& fx = GetFixture();
  const fs::path base = Base("infer_eval");
  CopyTree(fx.ds(), base / "ds");
  // Enough frames for inference to take a while: the Sampling strategy on the hard preset.
  const std::vector<std::string> infer = {"infer",
                                          "--data",
                                          "ds",
                                          "--heads",
                                          "synthetic:hard",
                                          "--strategy",
                                          "sampling",
                                          "--samples-per-vertex",
                                          "200",
                                          "--out",
                                          "out",
                                          "--threads",
                                          "1"};
  fs::create_directories(base / "reference");
  CopyTree(fx.ds(), base / "reference/ds");
  const Reference ref = RunReference(base / "reference", infer, "out");
  const std::vector<std::string> eval = {
      "eval", "--data", "ds", "--pred", "out", "--out", "report", "--symmetric-rotations", "100000"};
  const Reference ref_eval = RunReference(base / "reference", eval, "report");
  int infer_interrupted = 0, eval_interrupted = 0;
  for (int trial = 0; trial < 3; ++trial) {
    SCOPED_TRACE("trial " + std::to_string(trial));
    const fs::path dir = base / ("trial" + std::to_string(trial));
    CopyTree(fx.ds(), dir / "ds");
    infer_interrupted += RunAndKill(dir, infer, KillDelay(200 + trial, ref.seconds));
    ExpectOnlyCompleteFiles(ref.files, DigestTree(dir / "out"));
    std::vector<std::string> again = infer;
    again.push_back("--force");
    ASSERT_TRUE(RunOk(again, dir));
    EXPECT_EQ(DiffTrees(ref.files, DigestTree(dir / "out"), "uninterrupted", "rerun"), "");
    eval_interrupted += RunAndKill(dir, eval, KillDelay(300 + trial, ref_eval.seconds));
    ExpectOnlyCompleteFiles(ref_eval.files, DigestTree(dir / "report"));
    std::vector<std::string> eval_again = eval;
    eval_again.push_back("--force");
    ASSERT_TRUE(RunOk(eval_again, dir));
    EXPECT_EQ(DiffTrees(ref_eval.files, DigestTree(dir / "report"), "uninterrupted", "rerun"), "");
  }
  EXPECT_GE(infer_interrupted + eval_interrupted, 1);
  std::printf("infer: %d of 3 trials interrupted (%.3f s); eval: %d of 3 (%.3f s)\n", infer_interrupted,
              ref.seconds, eval_interrupted, ref_eval.seconds);
}

// show writes its PNG in one atomic rename: a kill leaves the old picture or the
// new one, never a mix, and a replaced file is a new inode (not rewritten in place).
TEST(Interruption, ShowReplacesItsPngAtomically) {
  const Fixture& fx = GetFixture();
  const fs::path base = Base("show");
  CopyTree(fx.ds(), base / "ds");
  const std::vector<std::string> sheet = {"show",    "ds", "--sheet", "--frames", "3",
                                          "--scale", "4",  "--out",   "p.png"};
  ASSERT_TRUE(RunOk({"show", "ds/frames/000000.json", "--out", "p.png"}, base));
  const std::string old_png = ReadText(base / "p.png");
  CheckEncodedImage(old_png, "old p.png");
  struct stat st_old;
  ASSERT_EQ(::stat((base / "p.png").c_str(), &st_old), 0);
  ChildOutput o;
  ASSERT_TRUE(RunOk(sheet, base, &o));
  const std::string new_png = ReadText(base / "p.png");
  struct stat st_new;
  ASSERT_EQ(::stat((base / "p.png").c_str(), &st_new), 0);
  EXPECT_NE(st_old.st_ino, st_new.st_ino) << "the PNG was rewritten in place, not renamed into place";
  EXPECT_NE(old_png, new_png);
  int interrupted = 0;
  for (int trial = 0; trial < 4; ++trial) {
    WriteText(base / "p.png", old_png);
    interrupted += RunAndKill(base, sheet, KillDelay(400 + trial, o.seconds));
    const std::string now = ReadText(base / "p.png");
    EXPECT_TRUE(now == old_png || now == new_png)
        << "trial " << trial << ": p.png is neither the old nor the new picture";
  }
  std::printf("show: %d of 4 trials interrupted (%.3f s)\n", interrupted, o.seconds);
}

// Failure injection: a full disk (a 400 KiB tmpfs, mounted when the test runs
// as root with mount(8) allowed; skipped otherwise). render stops with one line
// and exit 2, keeping its complete frames (each equal to the uninterrupted
// run's) and no temporaries; after space is freed, --resume completes the
// dataset to the same bytes. infer leaves no folder behind.
TEST(Interruption, DiskFullIsOneLineAndResumable) {
  const fs::path base = Base("disk_full");
  const fs::path mnt = base / "small";
  fs::create_directories(mnt);
  const std::string mount = "mount -t tmpfs -o size=400k tmpfs " + mnt.string() + " 2>/dev/null";
  if (::geteuid() != 0 || std::system(mount.c_str()) != 0) GTEST_SKIP() << "cannot mount a small tmpfs here";
  struct Unmount {
    fs::path p;
    ~Unmount() { std::system(("umount " + p.string() + " 2>/dev/null").c_str()); }
  } unmount{mnt};
  const Fixture& fx = GetFixture();
  fs::copy_file(fx.scene(), base / "tiny.yaml");
  const std::vector<std::string> render = {"render", "--scene",    "tiny.yaml", "--frames",
                                           "12",     "--progress", "none"};
  auto with = [&](const std::string& out, std::vector<std::string> extra = {}) {
    std::vector<std::string> a = render;
    a.insert(a.end(), {"--out", out});
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  ASSERT_TRUE(RunOk(with("reference"), base));
  const TreeDigest ref = DigestTree(base / "reference");
  ChildSpec spec;
  spec.args = with("small/ds");
  spec.cwd = base;
  const ChildOutput o = RunCpsim(spec);
  ASSERT_EQ(o.exit_code, 2) << o.Describe() << "(the dataset fits in 400 KiB? it should not)";
  EXPECT_EQ(CountLines(o.err), 1u) << o.err;
  EXPECT_NE(o.err.find("small/ds/frames/"), std::string::npos) << o.err;
  const TreeDigest partial = DigestTree(base / "small/ds");
  EXPECT_GE(ExpectOnlyCompleteFiles(ref, partial), 2);
  for (const auto& [path, v] : partial) EXPECT_FALSE(IsTemp(path)) << "temporary left behind: " << path;
  // infer on a full disk: no output folders left.
  CopyTree(fx.ds(), base / "ds");
  spec.args = {"infer", "--data",     "ds",           "--heads",    "oracle",
               "--out", "small/pred", "--dump-heads", "small/heads"};
  const ChildOutput oi = RunCpsim(spec);
  EXPECT_EQ(oi.exit_code, 2) << oi.Describe();
  EXPECT_EQ(CountLines(oi.err), 1u) << oi.err;
  EXPECT_FALSE(fs::exists(base / "small/pred"));
  EXPECT_FALSE(fs::exists(base / "small/heads"));
  // Free space (the PNGs of the reference fit once the EXRs of the partial run move away) and resume.
  const std::string grow = "mount -o remount,size=8m " + mnt.string() + " 2>/dev/null";
  ASSERT_EQ(std::system(grow.c_str()), 0);
  ASSERT_TRUE(RunOk(with("small/ds", {"--resume"}), base));
  EXPECT_EQ(DiffTrees(ref, DigestTree(base / "small/ds"), "uninterrupted", "resumed after disk full"), "");
}

}  // namespace
}  // namespace cpsim::reliability
