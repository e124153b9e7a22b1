// Assets (assets/, docs/scene-format.md "Assets"): image textures (PNG, JPEG),
// environment maps (OpenEXR, equirectangular, linear RGB) and triangle meshes
// (OBJ, PLY, anything assimp reads). The files in assets/ and the scene files in
// scenes/ are also compiled into the library, so builtin scenes work without the
// source tree.
//
// Reference resolution (in this order):
//   1. "builtin:NAME"   the embedded asset NAME (assets/NAME in the source tree);
//   2. an absolute path that exists;
//   3. a relative path that exists under the scene file's folder;
//   4. a bare NAME of an embedded asset ("wood.png");
//   otherwise an InputError. The resolved form is "builtin:NAME" or the absolute,
//   lexically normalised path; the resolved scene writes that form.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "sim/scene/categories.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

// A file compiled into the library: "scenes/mug.yaml", "assets/wood.png", ...
struct EmbeddedFile {
  std::string_view path;
  const unsigned char* data = nullptr;
  std::size_t size = 0;
  std::string_view Text() const { return {reinterpret_cast<const char*>(data), size}; }
};
// Every embedded file, sorted by path.
const std::vector<EmbeddedFile>& EmbeddedFiles();
// nullptr if absent.
const EmbeddedFile* FindEmbeddedFile(std::string_view path);
// Names of the embedded assets (paths under assets/, without the prefix).
std::vector<std::string> BuiltinAssetNames();

// Outcome of resolving a reference.
struct ResolvedAsset {
  std::string reference;                   // the resolved form ("builtin:NAME" or an absolute path)
  const EmbeddedFile* embedded = nullptr;  // set for builtin assets
  std::filesystem::path path;              // set for files
};

// Resolves `reference` as described above; `base_dir` may be empty (no relative
// lookup). Throws InputError(source, location, ...) when nothing matches.
ResolvedAsset ResolveAsset(const std::string& reference, const std::filesystem::path& base_dir,
                           const std::string& source, const std::string& location);

// Loaders; each throws InputError naming the asset (and `source`/`location`) for
// unreadable or malformed content or a size above kMaxImagePixels.
//  - Image textures: 8- or 16-bit PNG/JPEG, 1, 3 or 4 channels (alpha dropped),
//    converted from sRGB to linear RGB.
std::shared_ptr<const ImageRgb> LoadImageAsset(const ResolvedAsset& asset, const std::string& source,
                                               const std::string& location);
//  - Environment maps: OpenEXR with channels R, G, B (half or float), linear, used as is.
std::shared_ptr<const ImageRgb> LoadEnvironmentAsset(const ResolvedAsset& asset, const std::string& source,
                                                     const std::string& location);
//  - Meshes: assimp with triangulation; one MeshAsset part per assimp mesh, named
//    after it (an OBJ group "g sole" gives the part "sole"); normals and the
//    first uv channel kept when present.
std::shared_ptr<const MeshAsset> LoadMeshAsset(const ResolvedAsset& asset, const std::string& source,
                                               const std::string& location);

// Decoders on bytes (used by the loaders; `what` names the data in errors).
std::shared_ptr<const ImageRgb> DecodeImage(const void* data, std::size_t size, const std::string& what);
std::shared_ptr<const ImageRgb> DecodeExrRgb(const void* data, std::size_t size, const std::string& what);
std::shared_ptr<const MeshAsset> DecodeMesh(const void* data, std::size_t size, const std::string& extension,
                                            const std::string& what);

// sRGB transfer: encoded value in [0, 1] -> linear (IEC 61966-2-1).
double SrgbDecode(double encoded);

}  // namespace cpsim::sim
