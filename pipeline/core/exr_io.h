// Float and integer images as OpenEXR (scanline, ZIP compression unless
// ExrImage::compress is false, no premultiplication). Used for depth (channel "Z", float32 metres along the
// optical axis), instance ids (channel "id", uint32) and normals ("N.X", "N.Y",
// "N.Z", float32, camera frame). docs/formats.md.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace cpsim {

struct ExrChannel {
  std::string name;
  enum class Type { kFloat, kUint } type = Type::kFloat;
  std::vector<float> f;          // row-major width*height (kFloat)
  std::vector<std::uint32_t> u;  // row-major width*height (kUint)
};

struct ExrImage {
  int width = 0;
  int height = 0;
  std::vector<ExrChannel> channels;
  // ZIP_COMPRESSION (zlib, 16-line blocks); NO_COMPRESSION when false. Readers
  // handle both (ReadExr reports nothing about it).
  bool compress = true;

  // nullptr if absent.
  const ExrChannel* Find(const std::string& name) const;
};

// The bytes of the OpenEXR file of `image` (`what` names it in messages).
std::string EncodeExr(const ExrImage& image, const std::string& what);
// EncodeExr, then an atomic write (temporary name, then rename). Throws
// InputError on I/O failure.
void WriteExr(const std::filesystem::path& file, const ExrImage& image);
// Reads every channel (FLOAT and HALF are returned as kFloat, UINT as kUint).
// Throws InputError naming the file for a missing/corrupt file or a size above
// kMaxImagePixels.
ExrImage ReadExr(const std::filesystem::path& file);
// The same reader on an OpenEXR file held in memory (`what` names it in
// messages): the one EXR decoder (ReadExr reads the file with the bounded
// reader and calls it; the scene assets decode their embedded maps with it).
ExrImage DecodeExr(const void* data, std::size_t size, const std::string& what);
// Moves the float channel `name` out of `image`; throws InputError(what,
// "channel 'NAME'", ...) if it has none.
std::vector<float> TakeFloatChannel(ExrImage& image, const std::string& name, const std::string& what);
// Reads one float channel; throws InputError if it is missing.
std::vector<float> ReadExrFloatChannel(const std::filesystem::path& file, const std::string& name, int* width,
                                       int* height);

}  // namespace cpsim
