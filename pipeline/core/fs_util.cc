#include "pipeline/core/fs_util.h"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

#include "pipeline/core/error.h"

namespace fs = std::filesystem;

namespace cpsim {

fs::path TempPathFor(const fs::path& file) {
  return file.parent_path() / (file.filename().string() + ".tmp-" + std::to_string(::getpid()));
}

bool IsTempName(const std::string& name) { return name.find(".tmp-") != std::string::npos; }

void WriteAtomicWith(const fs::path& file, const std::function<void(const fs::path& tmp)>& write) {
  std::error_code ec;
  if (!file.parent_path().empty()) {
    fs::create_directories(file.parent_path(), ec);
    if (ec) throw InputError(file.parent_path().string(), "", "a folder cpsim can create (" + ec.message() + ")");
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

std::string ReadFileBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "a readable file (cannot open it)");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void PrepareOutputDir(const fs::path& dir, bool force, bool resume) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(dir.string(), "", "an output folder, but a file of that name exists");
    const bool empty = fs::is_empty(dir, ec);
    if (!empty && !force && !resume) {
      throw InputError(dir.string(), "", "an empty or new output folder; it exists and is not empty (pass --force to overwrite or --resume to continue)");
    }
    if (!empty && force && !resume) {
      for (const auto& entry : fs::directory_iterator(dir)) fs::remove_all(entry.path(), ec);
    }
    // Remove temporaries left by an interrupted run.
    std::vector<fs::path> stale;
    for (const auto& entry : fs::recursive_directory_iterator(dir, ec)) {
      if (entry.is_regular_file() && IsTempName(entry.path().filename().string())) stale.push_back(entry.path());
    }
    for (const auto& p : stale) fs::remove(p, ec);
  }
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "", "a folder cpsim can create (" + ec.message() + ")");
}

}  // namespace cpsim
