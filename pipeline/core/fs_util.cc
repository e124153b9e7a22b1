#include "pipeline/core/fs_util.h"

#include <signal.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/core/json_io.h"

namespace fs = std::filesystem;

namespace cpsim {

namespace {

// This machine's name as temporaries carry it (computed once).
std::string HostTagOnce() {
  char buf[256] = {0};
  std::string host = ::gethostname(buf, sizeof(buf) - 1) == 0 ? std::string(buf) : std::string();
  for (char& c : host) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_')
      c = '_';  // no '-': the pid follows the last one
  }
  return host.empty() ? std::string("localhost") : host.substr(0, 64);
}

const std::string& ThisHostTag() {
  static const std::string host = HostTagOnce();
  return host;
}

}  // namespace

fs::path TempPathFor(const fs::path& file) {
  const std::string& host = ThisHostTag();
  return file.parent_path() / (file.filename().string() + ".tmp-" + host + "-" + std::to_string(::getpid()));
}

bool IsTempName(const std::string& name) { return name.find(".tmp-") != std::string::npos; }

bool IsStaleTemporary(const fs::path& file, std::chrono::seconds other_host_age) {
  const std::string name = file.filename().string();
  const size_t at = name.rfind(".tmp-");
  if (at == std::string::npos) return false;
  const std::string tag = name.substr(at + 5);
  const size_t dash = tag.rfind('-');
  if (dash == std::string::npos) return true;  // "<file>.tmp-<pid>": written by an older cpsim
  const std::string host = tag.substr(0, dash), pid_text = tag.substr(dash + 1);
  long long pid = 0;
  const auto [end, err] = std::from_chars(pid_text.data(), pid_text.data() + pid_text.size(), pid);
  const bool pid_ok = err == std::errc() && end == pid_text.data() + pid_text.size() && pid > 0 &&
                      pid <= std::numeric_limits<pid_t>::max();
  if (pid_ok && host == ThisHostTag()) {
    // Its writer, if still running, is writing it now (another shard in a shared folder).
    const bool alive = ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
    return !alive;
  }
  // Another machine's (a shared folder on a network file system): its process
  // cannot be asked, so only a temporary left long ago is stale.
  std::error_code ec;
  const auto written = fs::last_write_time(file, ec);
  if (ec) return false;
  return fs::file_time_type::clock::now() - written > other_host_age;
}

void WriteAtomicWith(const fs::path& file, const std::function<void(const fs::path& tmp)>& write) {
  std::error_code ec;
  if (!file.parent_path().empty()) {
    fs::create_directories(file.parent_path(), ec);
    if (ec)
      throw InputError(file.parent_path().string(), "", "a folder cpsim can create (" + ec.message() + ")");
  }
  const fs::path tmp = TempPathFor(file);
  try {
    write(tmp);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(file.string(), "", "a writable destination (rename failed)");
  }
}

void WriteFileAtomic(const fs::path& file, const std::string& bytes) {
  WriteAtomicWith(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp.string(), "", "a writable file");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) throw InputError(tmp.string(), "", "a writable file (write failed; disk full?)");
  });
}

std::string AccessProblem(const std::error_code& ec) {
  switch (ec.value()) {
    case ENOENT:
      return "no such file or folder";
    case ELOOP:
      return "a loop of symbolic links";
    case ENAMETOOLONG:
      return "the name is too long for the file system";
    case EACCES:
    case EPERM:
      return "permission denied";
    case ENOTDIR:
      return "a part of the path is not a folder";
    case ENOSPC:
      return "the disk is full";
    case EROFS:
      return "the file system is read-only";
    default:
      return "cannot access it";
  }
}

namespace {

std::string SizeText(std::uintmax_t bytes) {
  if (bytes % kMiB == 0) return std::to_string(bytes / kMiB) + " MiB";
  return std::to_string(bytes) + " bytes";
}

}  // namespace

std::string DisplayPath(const fs::path& path) {
  const std::string s = path.string();
  if (s.size() <= 300) return s;
  return s.substr(0, 150) + "..." + s.substr(s.size() - 140) + " (" + std::to_string(s.size()) +
         " characters)";
}

std::uintmax_t CheckReadableFile(const fs::path& file, std::uintmax_t max_bytes, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(file, ec);
  if (st.type() == fs::file_type::not_found)
    throw InputError(DisplayPath(file), "", what + " (no such file)");
  if (ec) throw InputError(DisplayPath(file), "", what + " (" + AccessProblem(ec) + ")");
  if (st.type() == fs::file_type::directory)
    throw InputError(DisplayPath(file), "", what + " (it is a folder)");
  if (st.type() != fs::file_type::regular) {
    throw InputError(DisplayPath(file), "",
                     what + " (it is not a regular file but a device, FIFO or socket)");
  }
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw InputError(DisplayPath(file), "", what + " (" + AccessProblem(ec) + ")");
  if (size > max_bytes) {
    throw InputError(
        DisplayPath(file), "",
        what + " of at most " + SizeText(max_bytes) + " (it has " + std::to_string(size) + " bytes)");
  }
  return size;
}

std::string ReadFileBytes(const fs::path& file, std::uintmax_t max_bytes, const std::string& what) {
  const std::uintmax_t size = CheckReadableFile(file, max_bytes, what);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(DisplayPath(file), "", what + " (cannot open it)");
  std::string bytes(static_cast<size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) {
    throw InputError(DisplayPath(file), "",
                     what + " (read " + std::to_string(in.gcount()) + " of its " + std::to_string(size) +
                         " bytes; did it change while cpsim read it?)");
  }
  return bytes;
}

bool IsValidNameComponent(const std::string& name) {
  if (name.empty() || name.size() > 128 || name.front() == '.') return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

void CheckNameComponent(const std::string& name, const std::string& source, const std::string& location) {
  if (IsValidNameComponent(name)) return;
  std::string shown = name.size() > 60 ? name.substr(0, 60) + "..." : name;
  for (char& c : shown) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  throw InputError(
      source, location,
      "a name of 1 to 128 characters from [A-Za-z0-9._-], not starting with '.' (it becomes a file "
      "or folder name), got '" +
          shown + "'");
}

fs::path ResolvedPath(const fs::path& path) {
  std::error_code ec;
  fs::path abs = fs::absolute(path, ec);
  if (ec) abs = path;
  fs::path resolved = fs::weakly_canonical(abs, ec);
  if (ec) resolved = abs.lexically_normal();
  // Drop a trailing empty component ("a/b/" -> "a/b").
  fs::path out;
  for (const auto& part : resolved) {
    if (!part.empty()) out /= part;
  }
  return out;
}

bool IsSameOrInside(const fs::path& inner, const fs::path& outer) {
  const fs::path a = ResolvedPath(inner);
  const fs::path b = ResolvedPath(outer);
  auto ia = a.begin();
  for (auto ib = b.begin(); ib != b.end(); ++ib, ++ia) {
    if (ia == a.end() || *ia != *ib) return false;
  }
  return true;
}

fs::path ResolveInside(const fs::path& base, const std::string& relative, const std::string& source,
                       const std::string& location) {
  const fs::path p(relative);
  bool climbs = false;
  for (const auto& part : p) climbs = climbs || part == "..";
  if (relative.empty() || p.is_absolute() || climbs) {
    throw InputError(source, location,
                     "a relative path inside '" + DisplayPath(base) + "' (no leading '/', no '..'), got '" +
                         DisplayPath(p) + "'");
  }
  const fs::path candidate = base / p;
  if (!IsSameOrInside(candidate, base)) {
    throw InputError(source, location,
                     "a path inside '" + DisplayPath(base) + "', got '" + DisplayPath(p) +
                         "' (it leads outside through a symbolic link)");
  }
  return candidate;
}

void CheckOutputApart(const NamedPath& out, const std::vector<NamedPath>& inputs) {
  for (const NamedPath& in : inputs) {
    if (in.path.empty()) continue;
    const bool out_in_input = IsSameOrInside(out.path, in.path);
    const bool input_in_out = IsSameOrInside(in.path, out.path);
    if (!out_in_input && !input_in_out) continue;
    const std::string relation = out_in_input && input_in_out ? "it is"
                                 : out_in_input               ? "it lies inside"
                                                              : "it contains";
    throw InputError(out.option + " '" + DisplayPath(out.path) + "'", "",
                     "an output apart from what the command reads (" + relation + " " + in.option + " '" +
                         DisplayPath(in.path) +
                         "'; cpsim never writes over its input, with or without --force)");
  }
}

std::string OutputMarkerKind(const fs::path& dir) {
  const fs::path file = dir / kOutputMarkerName;
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return "";
  try {
    const Json j = Json::parse(ReadFileBytes(file, 4096), nullptr, /*allow_exceptions=*/false);
    if (!j.is_object() || j.value("format", "") != "cpsim-output" || !j.contains("kind") ||
        !j["kind"].is_string()) {
      return "";
    }
    return j["kind"].get<std::string>();
  } catch (const InputError&) {
    return "";
  }
}

namespace {

std::string MarkerText(const std::string& kind) {
  return "{\n  \"format\": \"cpsim-output\",\n  \"version\": 1,\n  \"kind\": \"" + kind + "\"\n}\n";
}

}  // namespace

void PrepareOutputDir(const fs::path& dir, bool force, bool resume, const std::string& kind) {
  CPSIM_CHECK(!kind.empty(), "PrepareOutputDir needs the kind of output");
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (st.type() != fs::file_type::not_found && ec) {
    throw InputError(DisplayPath(dir), "", "an output folder cpsim can use (" + AccessProblem(ec) + ")");
  }
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) {
      throw InputError(DisplayPath(dir), "", "an output folder, but a file of that name exists");
    }
    const bool empty = fs::is_empty(dir, ec);
    if (ec) throw InputError(DisplayPath(dir), "", "a readable output folder (" + AccessProblem(ec) + ")");
    const std::string marker = empty ? std::string() : OutputMarkerKind(dir);
    if (!empty && !force && !resume) {
      throw InputError(DisplayPath(dir), "",
                       "an empty or new output folder; it exists and is not empty (pass --force to replace a "
                       "previous cpsim " +
                           kind + " output there or --resume to continue)");
    }
    if (!empty && !marker.empty() && marker != kind) {
      throw InputError(DisplayPath(dir), "",
                       "a folder for a cpsim " + kind + " output (its " + kOutputMarkerName +
                           " says it holds a cpsim " + marker + ": choose another folder)");
    }
    if (!empty && force && !resume) {
      if (marker.empty()) {
        throw InputError(
            DisplayPath(dir), "",
            "a previous cpsim output folder for --force to replace (it has no " +
                std::string(kOutputMarkerName) +
                ", so its files are not cpsim's, and cpsim never deletes them: move them away or choose "
                "another folder)");
      }
      for (const auto& entry : fs::directory_iterator(dir, ec)) {
        fs::remove_all(entry.path(), ec);
        if (ec) {
          throw InputError(
              DisplayPath(entry.path()), "",
              "a file cpsim can remove to replace its previous output (" + AccessProblem(ec) + ")");
        }
      }
    }
    // Remove temporaries left by an interrupted run, never those of a running
    // writer (another shard rendering into the same folder).
    std::vector<fs::path> stale;
    for (const auto& entry : fs::recursive_directory_iterator(dir, ec)) {
      if (entry.is_regular_file() && IsStaleTemporary(entry.path())) stale.push_back(entry.path());
    }
    for (const auto& p : stale) fs::remove(p, ec);
  }
  const bool existed = fs::exists(dir, ec);
  fs::create_directories(dir, ec);
  if (ec) throw InputError(DisplayPath(dir), "", "a folder cpsim can create (" + AccessProblem(ec) + ")");
  if (OutputMarkerKind(dir) != kind) {
    try {
      WriteFileAtomic(dir / kOutputMarkerName, MarkerText(kind));
    } catch (...) {
      // No marker (a full disk): a folder made here is removed again (no partial output).
      if (!existed) fs::remove(dir, ec);
      throw;
    }
  }
}

}  // namespace cpsim
