// Helpers of the reliability tests (docs/reliability.md): run the real `cpsim`
// binary as a child process (fork/exec, no shell), capture its exit status and
// output, and compare folder trees by content digests.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace cpsim::reliability {

namespace fs = std::filesystem;

inline std::string CpsimBinary() { return std::string(CPSIM_BINARY_DIR) + "/cpsim"; }

inline std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void WriteText(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

struct ChildOutput {
  int exit_code = -1;  // WEXITSTATUS, or -1 if it did not exit normally
  int signal = 0;      // the terminating signal, if any
  std::string out;     // stdout
  std::string err;     // stderr
  double seconds = 0;  // wall time
  std::string Describe() const {
    std::ostringstream s;
    s << "exit " << exit_code << (signal ? " signal " + std::to_string(signal) : std::string())
      << "\n--- stderr:\n"
      << err << "--- stdout (first 2000 chars):\n"
      << out.substr(0, 2000);
    return s.str();
  }
};

struct ChildSpec {
  std::vector<std::string> args;      // after the binary name
  fs::path cwd;                       // working directory ("" = inherit)
  long long address_space_limit = 0;  // RLIMIT_AS in bytes (0 = none)
  double timeout_s = 120.0;           // SIGKILL after this long (a hang is a failure)
};

// Starts cpsim with stdout/stderr redirected to `out_file`/`err_file`; returns the pid.
inline pid_t StartCpsim(const ChildSpec& spec, const fs::path& out_file, const fs::path& err_file) {
  std::vector<std::string> argv_s = {CpsimBinary()};
  argv_s.insert(argv_s.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0) ::_exit(126);
    ::dup2(o, STDOUT_FILENO);
    ::dup2(e, STDERR_FILENO);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    if (!spec.cwd.empty() && ::chdir(spec.cwd.c_str()) != 0) ::_exit(126);
    if (spec.address_space_limit > 0) {
      struct rlimit r;
      r.rlim_cur = r.rlim_max = static_cast<rlim_t>(spec.address_space_limit);
      ::setrlimit(RLIMIT_AS, &r);
    }
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// Waits for `pid`, killing it after `timeout_s`; fills exit_code/signal.
inline void WaitChild(pid_t pid, double timeout_s, ChildOutput* o) {
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  while (true) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  o->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFEXITED(status)) o->exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) o->signal = WTERMSIG(status);
}

// Runs cpsim to completion. Output files go to a per-process scratch folder.
inline ChildOutput RunCpsim(const ChildSpec& spec) {
  const fs::path scratch =
      fs::temp_directory_path() / "cpsim_tests" / ("reliability_io." + std::to_string(::getpid()));
  fs::create_directories(scratch);
  const fs::path out_file = scratch / "stdout", err_file = scratch / "stderr";
  ChildOutput o;
  const pid_t pid = StartCpsim(spec, out_file, err_file);
  WaitChild(pid, spec.timeout_s, &o);
  o.out = ReadText(out_file);
  o.err = ReadText(err_file);
  return o;
}

inline ChildOutput RunCpsim(std::vector<std::string> args) {
  ChildSpec spec;
  spec.args = std::move(args);
  return RunCpsim(spec);
}

inline size_t CountLines(const std::string& s) {
  return static_cast<size_t>(std::count(s.begin(), s.end(), '\n'));
}

// 64-bit FNV-1a of a byte string (a checksum for comparisons, not security).
inline std::uint64_t Fnv1a(const std::string& bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Every regular file under `root` (relative path) -> (size, FNV-1a digest).
using TreeDigest = std::map<std::string, std::pair<std::uintmax_t, std::uint64_t>>;

inline TreeDigest DigestTree(const fs::path& root) {
  TreeDigest d;
  if (!fs::exists(root)) return d;
  if (fs::is_regular_file(root)) {
    const std::string bytes = ReadText(root);
    d["."] = {bytes.size(), Fnv1a(bytes)};
    return d;
  }
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    const std::string bytes = ReadText(e.path());
    d[fs::relative(e.path(), root).string()] = {bytes.size(), Fnv1a(bytes)};
  }
  return d;
}

// Human-readable differences between two digests ("" if equal).
inline std::string DiffTrees(const TreeDigest& a, const TreeDigest& b, const std::string& name_a = "a",
                             const std::string& name_b = "b") {
  std::ostringstream s;
  for (const auto& [path, v] : a) {
    const auto it = b.find(path);
    if (it == b.end()) {
      s << path << ": only in " << name_a << "\n";
    } else if (it->second != v) {
      s << path << ": differs (" << v.first << " vs " << it->second.first << " bytes)\n";
    }
  }
  for (const auto& [path, v] : b) {
    if (!a.count(path)) s << path << ": only in " << name_b << "\n";
  }
  return s.str();
}

// Copies a folder tree (replacing `to`).
inline void CopyTree(const fs::path& from, const fs::path& to) {
  fs::remove_all(to);
  fs::create_directories(to.parent_path());
  fs::copy(from, to, fs::copy_options::recursive);
}

// Replaces the first occurrence of `from` in `file` by `to`; returns false if absent.
inline bool ReplaceInFile(const fs::path& file, const std::string& from, const std::string& to) {
  std::string text = ReadText(file);
  const auto pos = text.find(from);
  if (pos == std::string::npos) return false;
  text.replace(pos, from.size(), to);
  WriteText(file, text);
  return true;
}

}  // namespace cpsim::reliability
