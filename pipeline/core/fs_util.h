// File-system helpers: atomic writes (temporary name, then rename) so that an
// interrupted run never leaves a partial file under a final name.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace cpsim {

// Writes `bytes` to `file` atomically: `<file>.tmp-<pid>` then rename(2).
// Creates parent folders. Throws InputError if the folder is not writable.
void WriteFileAtomic(const std::filesystem::path& file, const std::string& bytes);

// Runs `write(tmp_path)` to produce the file under a temporary name in the same
// folder, then renames it into place; removes the temporary on failure.
void WriteAtomicWith(const std::filesystem::path& file,
                     const std::function<void(const std::filesystem::path& tmp)>& write);

// Reads a whole file; throws InputError(file, "", "a readable file") if it cannot.
std::string ReadFileBytes(const std::filesystem::path& file);

// Temporary name used by the atomic writers for `file` (same folder).
std::filesystem::path TempPathFor(const std::filesystem::path& file);
// True iff `name` is one of cpsim's temporary names (left behind by a kill).
bool IsTempName(const std::string& name);

// Prepares an output folder: creates it if missing. If it exists and holds
// anything, throws InputError unless `force` (then the content is removed) or
// `resume` (then it is kept). Stale temporary files are removed in both cases.
void PrepareOutputDir(const std::filesystem::path& dir, bool force, bool resume);

}  // namespace cpsim
