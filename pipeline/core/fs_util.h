// File-system helpers: atomic writes (temporary name, then rename) so that an
// interrupted run never leaves a partial file under a final name.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace cpsim {

// Writes `bytes` to `file` atomically: TempPathFor(file) then rename(2).
// Creates parent folders. Throws InputError if the folder is not writable.
void WriteFileAtomic(const std::filesystem::path& file, const std::string& bytes);

// Runs `write(tmp_path)` to produce the file under a temporary name in the same
// folder, then renames it into place; removes the temporary on failure.
void WriteAtomicWith(const std::filesystem::path& file,
                     const std::function<void(const std::filesystem::path& tmp)>& write);

// Temporary name used by the atomic writers for `file` (same folder):
// `<file>.tmp-<host>-<pid>` (host: gethostname, characters other than
// [A-Za-z0-9._] as '_').
std::filesystem::path TempPathFor(const std::filesystem::path& file);
// Whether the temporary `file` (IsTempName) was left by a writer that is gone,
// so that an output folder's preparation may remove it: one of this machine
// whose process no longer runs, one of another machine older than
// `other_host_age`, or one in the older `<file>.tmp-<pid>` form. A running
// writer's temporary (another shard rendering into the same folder) is never
// stale.
bool IsStaleTemporary(const std::filesystem::path& file,
                      std::chrono::seconds other_host_age = std::chrono::hours(24));
// True iff `name` is one of cpsim's temporary names (left behind by a kill).
bool IsTempName(const std::string& name);

// ---------------------------------------------------------------------------
// Bounded reads (docs/reliability.md, "Every read is bounded").
//
// Every file cpsim reads is first checked to be a regular file (after following
// symbolic links: not a folder, device such as /dev/zero, FIFO or socket) of at
// most the size its format allows; only then is it opened. Each limit is far
// above what a valid file of that format can hold at cpsim's own limits.
inline constexpr std::uintmax_t kMiB = std::uintmax_t{1} << 20;
inline constexpr std::uintmax_t kMaxJsonBytes = 64 * kMiB;  // one annotation, manifest, meta or report file
inline constexpr std::uintmax_t kMaxJsonLinesBytes =
    4096 * kMiB;                                               // predictions.jsonl, records.jsonl (streamed)
inline constexpr std::uintmax_t kMaxSceneBytes = 16 * kMiB;    // a scene file (YAML)
inline constexpr std::uintmax_t kMaxImageBytes = 1024 * kMiB;  // a PNG/JPEG/EXR file (64 Mpixel at 16 bytes)
inline constexpr std::uintmax_t kMaxNpyBytes = 1024 * kMiB;    // one .npy head
inline constexpr std::uintmax_t kMaxModelBytes = 2048 * kMiB;  // an ONNX model (protobuf's own 2 GiB limit)
inline constexpr std::uintmax_t kMaxAssetBytes = 1024 * kMiB;  // a mesh, texture or environment map

// Throws InputError(file, "", ...) unless `file` names a regular file (symbolic
// links followed) of at most `max_bytes` bytes; returns its size. `what` names
// the expected content in the message ("a JSON file", "a PNG image", ...).
std::uintmax_t CheckReadableFile(const std::filesystem::path& file, std::uintmax_t max_bytes,
                                 const std::string& what = "a readable file");

// Reads a whole file after CheckReadableFile; throws InputError if it cannot
// (the file changed size while read, an I/O error).
std::string ReadFileBytes(const std::filesystem::path& file, std::uintmax_t max_bytes = kMaxJsonBytes,
                          const std::string& what = "a readable file");

// The reason a file-system access failed, in cpsim's words ("no such file or
// folder", "a loop of symbolic links", "the name is too long for the file
// system", ...): a library's own text, such as "filesystem error: status: Too
// many levels of symbolic links [...]", never reaches the user.
std::string AccessProblem(const std::error_code& ec);

// A path for messages: at most 300 characters (a 100,000-character name is
// shown by its start and its end).
std::string DisplayPath(const std::filesystem::path& path);

// ---------------------------------------------------------------------------
// Names from data (docs/reliability.md, "Paths stay inside their folder").
//
// A name that cpsim turns into a file or folder name (scene, dataset, category
// and asset names, suite entries, the dataset field of predictions) must be one
// path component: 1 to 128 characters of [A-Za-z0-9._-], not starting with '.'
// (so never "", ".", ".." or a hidden file), no '/'. Throws
// InputError(source, location, ...) otherwise.
void CheckNameComponent(const std::string& name, const std::string& source, const std::string& location);
bool IsValidNameComponent(const std::string& name);

// A relative path from data (an annotation's image.rgb, an asset reference)
// that must stay inside `base`: relative, no '..' component, and, after
// symbolic links are resolved, still under `base`. Returns base / relative.
std::filesystem::path ResolveInside(const std::filesystem::path& base, const std::string& relative,
                                    const std::string& source, const std::string& location);

// ---------------------------------------------------------------------------
// Output folders (docs/reliability.md, "Never destroy what the user had").

// One path a command reads or writes, with the option that named it.
struct NamedPath {
  std::string option;  // "--data", "--out", "shard 2", ...
  std::filesystem::path path;
};

// The path with symbolic links and '.'/'..' resolved as far as it exists.
std::filesystem::path ResolvedPath(const std::filesystem::path& path);
// True iff `inner` is `outer` or lies inside it (both resolved first).
bool IsSameOrInside(const std::filesystem::path& inner, const std::filesystem::path& outer);

// Throws InputError(out.option, ...) if `out` is, contains or lies inside any of
// `inputs` (after resolving symbolic links and '..'): a command must never
// delete or overwrite what it reads, whatever --force says. Call it before
// anything is written.
void CheckOutputApart(const NamedPath& out, const std::vector<NamedPath>& inputs);

// The file that marks a folder as cpsim's output of a kind ("dataset",
// "predictions", "report", "run", "ablation", "heads", "overlays"):
// DIR/.cpsim-output.json = {"format": "cpsim-output", "version": 1, "kind": K}.
inline constexpr char kOutputMarkerName[] = ".cpsim-output.json";
// The kind recorded in dir's marker, or "" if it has none (or an unreadable one).
std::string OutputMarkerKind(const std::filesystem::path& dir);

// Prepares an output folder of `kind` and marks it (kOutputMarkerName):
//  - missing or empty: created;
//  - not empty, `resume`: kept (the caller verifies what it keeps);
//  - not empty, `force`: its content is removed, but only if its marker says
//    it is a previous cpsim output of the same kind; a folder without the
//    marker (foreign files) or of another kind is refused with one line;
//  - not empty otherwise: refused (pass --force or --resume).
// Stale temporary files of an interrupted run are removed. A file of that
// name, or a folder cpsim cannot create, is an InputError.
void PrepareOutputDir(const std::filesystem::path& dir, bool force, bool resume, const std::string& kind);

}  // namespace cpsim
