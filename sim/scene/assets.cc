#include "sim/scene/assets.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/Importer.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"

namespace cpsim::sim {

// Defined in the generated embedded_files.cc (sim/scene/CMakeLists.txt).
const EmbeddedFile* EmbeddedFileTable(std::size_t* count);

namespace {

constexpr std::string_view kBuiltinPrefix = "builtin:";
constexpr std::size_t kMaxMeshTriangles = 4u << 20;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string ReadBytes(const ResolvedAsset& asset, const std::string& source, const std::string& location) {
  if (asset.embedded != nullptr) return std::string(asset.embedded->Text());
  try {
    return ReadFileBytes(asset.path, kMaxAssetBytes, "an asset file");
  } catch (const InputError& e) {
    throw InputError(
        source, location,
        "expected a readable asset file '" + DisplayPath(asset.path) + "' (" + e.expectation() + ")");
  }
}

std::string Extension(const ResolvedAsset& asset) {
  const std::string name =
      asset.embedded != nullptr ? std::string(asset.embedded->path) : asset.path.filename().string();
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? std::string() : Lower(name.substr(dot + 1));
}

// Process-wide cache of decoded builtin assets (immutable once decoded).
template <typename T>
std::shared_ptr<const T> CachedBuiltin(const ResolvedAsset& asset, const std::string& kind,
                                       const std::function<std::shared_ptr<const T>()>& load) {
  if (asset.embedded == nullptr) return load();
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const void>> cache;
  const std::string key = kind + ":" + asset.reference;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = cache.find(key);
    if (it != cache.end()) return std::static_pointer_cast<const T>(it->second);
  }
  std::shared_ptr<const T> value = load();
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace(key, value);
  return value;
}

}  // namespace

const std::vector<EmbeddedFile>& EmbeddedFiles() {
  static const std::vector<EmbeddedFile> files = [] {
    std::size_t n = 0;
    const EmbeddedFile* table = EmbeddedFileTable(&n);
    std::vector<EmbeddedFile> v(table, table + n);
    std::sort(v.begin(), v.end(),
              [](const EmbeddedFile& a, const EmbeddedFile& b) { return a.path < b.path; });
    return v;
  }();
  return files;
}

const EmbeddedFile* FindEmbeddedFile(std::string_view path) {
  for (const EmbeddedFile& f : EmbeddedFiles()) {
    if (f.path == path) return &f;
  }
  return nullptr;
}

std::vector<std::string> BuiltinAssetNames() {
  std::vector<std::string> names;
  for (const EmbeddedFile& f : EmbeddedFiles()) {
    if (f.path.starts_with("assets/")) names.emplace_back(f.path.substr(7));
  }
  return names;
}

ResolvedAsset ResolveAsset(const std::string& reference, const std::filesystem::path& base_dir,
                           const std::string& source, const std::string& location) {
  namespace fs = std::filesystem;
  ResolvedAsset out;
  auto builtin = [&](const std::string& name) {
    out.embedded = FindEmbeddedFile("assets/" + name);
    out.reference = std::string(kBuiltinPrefix) + name;
    return out.embedded != nullptr;
  };
  std::string names;
  for (const std::string& n : BuiltinAssetNames()) names += (names.empty() ? "" : ", ") + n;
  if (reference.empty()) throw InputError(source, location, "expected a non-empty asset reference");
  if (reference.starts_with(kBuiltinPrefix)) {
    if (builtin(reference.substr(kBuiltinPrefix.size()))) return out;
    throw InputError(source, location,
                     "expected a builtin asset (one of " + names + "), got '" + reference + "'");
  }
  const fs::path p(reference);
  std::error_code ec;
  if (p.is_absolute()) {
    if (fs::is_regular_file(p, ec)) {
      out.path = p.lexically_normal();
      out.reference = out.path.string();
      return out;
    }
    throw InputError(source, location, "expected an existing asset file, got '" + reference + "'");
  }
  if (!base_dir.empty()) {
    // A relative reference stays inside the scene's folder (no '..', no
    // symbolic link out of it); docs/scene-format.md, "Assets".
    bool climbs = false;
    for (const auto& part : p) climbs = climbs || part == "..";
    if (climbs) {
      throw InputError(source, location,
                       "expected an asset path inside the scene's folder '" + DisplayPath(base_dir) +
                           "' (no '..'), an absolute path or a builtin asset, got '" + DisplayPath(p) + "'");
    }
    const fs::path candidate = fs::absolute(base_dir / p, ec).lexically_normal();
    if (fs::exists(candidate, ec) && !IsSameOrInside(candidate, base_dir)) {
      throw InputError(source, location,
                       "expected an asset path inside the scene's folder '" + DisplayPath(base_dir) +
                           "', got '" + DisplayPath(p) + "' (a symbolic link leads outside)");
    }
    if (!ec && fs::is_regular_file(candidate, ec)) {
      out.path = candidate;
      out.reference = candidate.string();
      return out;
    }
  }
  if (builtin(reference)) return out;
  throw InputError(source, location,
                   "expected an asset file under '" +
                       (base_dir.empty() ? std::string("<none>") : base_dir.string()) +
                       "' or a builtin asset (" + names + "), got '" + reference + "'");
}

double SrgbDecode(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

std::shared_ptr<const ImageRgb> DecodeImage(const void* data, std::size_t size, const std::string& what) {
  if (size == 0 || size > (1u << 30))
    throw InputError(what, "", "expected a PNG or JPEG image (empty or too large)");
  const cv::Mat buffer(1, static_cast<int>(size), CV_8U, const_cast<void*>(data));
  cv::Mat img;
  try {
    img = cv::imdecode(buffer, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception& e) {
    throw InputError(what, "", std::string("expected a decodable image (") + e.what() + ")");
  }
  if (img.empty()) throw InputError(what, "", "expected a decodable PNG or JPEG image");
  if (static_cast<long long>(img.cols) * img.rows > kMaxImagePixels) {
    throw InputError(what, "", "expected an image of at most " + std::to_string(kMaxImagePixels) + " pixels");
  }
  const double scale = img.depth() == CV_16U ? 1.0 / 65535.0 : img.depth() == CV_8U ? 1.0 / 255.0 : 0.0;
  if (scale == 0.0) throw InputError(what, "", "expected an 8- or 16-bit image");
  auto out = std::make_shared<ImageRgb>();
  out->width = img.cols;
  out->height = img.rows;
  out->rgb.resize(static_cast<std::size_t>(img.cols) * img.rows * 3);
  const int ch = img.channels();
  if (ch != 1 && ch != 3 && ch != 4) throw InputError(what, "", "expected an image with 1, 3 or 4 channels");
  // 8-bit: a lookup table of the 256 encoded values.
  std::vector<float> lut(256);
  for (int i = 0; i < 256; ++i) lut[static_cast<std::size_t>(i)] = static_cast<float>(SrgbDecode(i / 255.0));
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      float rgb[3];
      for (int c = 0; c < 3; ++c) {
        // OpenCV stores BGR(A); grey images repeat the one channel.
        const int src = ch == 1 ? 0 : 2 - c;
        if (img.depth() == CV_8U) {
          rgb[c] = lut[img.ptr<unsigned char>(y)[x * ch + src]];
        } else {
          rgb[c] = static_cast<float>(SrgbDecode(img.ptr<unsigned short>(y)[x * ch + src] * scale));
        }
      }
      float* dst = &out->rgb[(static_cast<std::size_t>(y) * img.cols + x) * 3];
      dst[0] = rgb[0];
      dst[1] = rgb[1];
      dst[2] = rgb[2];
    }
  }
  return out;
}

std::shared_ptr<const ImageRgb> DecodeExrRgb(const void* data, std::size_t size, const std::string& what) {
  const ExrImage image = DecodeExr(data, size, what);  // InputError naming `what`
  const ExrChannel* channels[3] = {image.Find("R"), image.Find("G"), image.Find("B")};
  for (int k = 0; k < 3; ++k) {
    if (channels[k] == nullptr || channels[k]->type != ExrChannel::Type::kFloat) {
      throw InputError(
          what, "",
          std::string("expected an EXR image with float channels R, G, B (missing ") + "RGB"[k] + ")");
    }
  }
  auto out = std::make_shared<ImageRgb>();
  out->width = image.width;
  out->height = image.height;
  const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  out->rgb.assign(n * 3, 0.0f);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      const float v = channels[k]->f[i];
      if (!std::isfinite(v) || v < 0.0f)
        throw InputError(what, "", "expected finite, non-negative EXR radiance values");
      out->rgb[i * 3 + static_cast<std::size_t>(k)] = v;
    }
  }
  return out;
}

std::shared_ptr<const MeshAsset> DecodeMesh(const void* data, std::size_t size, const std::string& extension,
                                            const std::string& what) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFileFromMemory(
      data, size, aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure,
      extension.c_str());
  if (scene == nullptr || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || scene->mNumMeshes == 0) {
    throw InputError(what, "",
                     std::string("expected a mesh assimp can read (") + importer.GetErrorString() + ")");
  }
  auto out = std::make_shared<MeshAsset>();
  std::size_t total = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if ((am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;  // points and lines
    auto mesh = std::make_shared<TriangleMesh>();
    mesh->positions.reserve(am->mNumVertices);
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        throw InputError(what, "", "expected finite vertex positions");
      }
      mesh->positions.emplace_back(p.x, p.y, p.z);
      if (am->HasNormals()) {
        const aiVector3D& n = am->mNormals[i];
        mesh->normals.emplace_back(n.x, n.y, n.z);
      }
      if (am->HasTextureCoords(0))
        mesh->uvs.emplace_back(am->mTextureCoords[0][i].x, am->mTextureCoords[0][i].y);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh->triangles.push_back({face.mIndices[0], face.mIndices[1], face.mIndices[2]});
    }
    total += mesh->triangles.size();
    if (total > kMaxMeshTriangles) {
      throw InputError(what, "",
                       "expected a mesh of at most " + std::to_string(kMaxMeshTriangles) + " triangles");
    }
    if (mesh->triangles.empty()) continue;
    out->parts.push_back({std::string(am->mName.C_Str()), std::move(mesh)});
  }
  if (out->parts.empty()) throw InputError(what, "", "expected a mesh with at least one triangle");
  return out;
}

namespace {
// Decoder errors name the asset; rethrown at the scene key that referenced it.
template <typename F>
auto AtKey(const ResolvedAsset& asset, const std::string& source, const std::string& location, F&& decode) {
  try {
    return decode();
  } catch (const InputError& e) {
    throw InputError(source, location, e.expectation() + " in asset '" + asset.reference + "'");
  }
}
}  // namespace

std::shared_ptr<const ImageRgb> LoadImageAsset(const ResolvedAsset& asset, const std::string& source,
                                               const std::string& location) {
  return CachedBuiltin<ImageRgb>(asset, "image", [&] {
    const std::string bytes = ReadBytes(asset, source, location);
    return AtKey(asset, source, location,
                 [&] { return DecodeImage(bytes.data(), bytes.size(), asset.reference); });
  });
}

std::shared_ptr<const ImageRgb> LoadEnvironmentAsset(const ResolvedAsset& asset, const std::string& source,
                                                     const std::string& location) {
  return CachedBuiltin<ImageRgb>(asset, "exr", [&] {
    const std::string bytes = ReadBytes(asset, source, location);
    return AtKey(asset, source, location,
                 [&] { return DecodeExrRgb(bytes.data(), bytes.size(), asset.reference); });
  });
}

std::shared_ptr<const MeshAsset> LoadMeshAsset(const ResolvedAsset& asset, const std::string& source,
                                               const std::string& location) {
  return CachedBuiltin<MeshAsset>(asset, "mesh", [&] {
    const std::string bytes = ReadBytes(asset, source, location);
    auto mesh = AtKey(asset, source, location, [&] {
      return DecodeMesh(bytes.data(), bytes.size(), Extension(asset), asset.reference);
    });
    auto named = std::make_shared<MeshAsset>(*mesh);
    named->name = asset.reference;
    return std::shared_ptr<const MeshAsset>(named);
  });
}

}  // namespace cpsim::sim
