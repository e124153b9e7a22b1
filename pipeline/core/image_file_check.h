// Structural checks of encoded image files before they are decoded.
//
// Why: libpng and libjpeg print their own warnings straight to stderr when a
// file is truncated or corrupt ("libpng error: Read Error", "Premature end of
// JPEG file"), before OpenCV returns an empty image. cpsim promises exactly one
// line on stderr per bad input (docs/reliability.md, "Bad input"), so a reader
// checks the bytes first and throws an InputError naming the file and the byte
// offset; the decoder then only sees structurally complete files.
//
// PNG (signature \x89PNG\r\n\x1a\n): every chunk's length fits in the file, its
// CRC-32 (ISO 3309, as PNG specifies) matches, the first chunk is IHDR, and the
// file ends with IEND with nothing after it. JPEG (FF D8): the file ends with the
// EOI marker FF D9. Other formats are left to the decoder.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"

namespace cpsim {

namespace internal {

inline std::uint32_t Crc32(const unsigned char* data, size_t n, std::uint32_t crc = 0) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

inline std::uint32_t BigEndian32(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

}  // namespace internal

// Throws InputError(source, "byte N", "expected ...") if `bytes` is a PNG or
// JPEG file that is truncated or structurally corrupt (see above); returns
// normally for a complete PNG/JPEG and for any other content.
inline void CheckEncodedImage(const std::string& bytes, const std::string& source) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n >= 8 && std::equal(kPng, kPng + 8, b)) {
    size_t pos = 8;
    bool first = true;
    while (true) {
      if (n - pos < 12) {
        throw InputError(source, "byte " + std::to_string(pos),
                         "expected a complete PNG file (truncated: no IEND chunk)");
      }
      const std::uint32_t length = internal::BigEndian32(b + pos);
      const std::string type(bytes, pos + 4, 4);
      if (length > n - pos - 12) {
        throw InputError(source, "byte " + std::to_string(pos),
                         "expected a complete PNG file (chunk '" + type + "' is truncated)");
      }
      if (first && type != "IHDR") {
        throw InputError(source, "byte " + std::to_string(pos),
                         "expected a PNG file starting with an IHDR chunk");
      }
      const std::uint32_t stored = internal::BigEndian32(b + pos + 8 + length);
      if (internal::Crc32(b + pos + 4, length + 4) != stored) {
        throw InputError(source, "byte " + std::to_string(pos),
                         "expected an intact PNG file (CRC mismatch in chunk '" + type + "')");
      }
      pos += 12 + length;
      first = false;
      if (type == "IEND") {
        if (pos != n) {
          throw InputError(source, "byte " + std::to_string(pos),
                           "expected nothing after the PNG IEND chunk");
        }
        return;
      }
    }
  }
  if (n >= 2 && b[0] == 0xFF && b[1] == 0xD8) {
    if (n < 4 || b[n - 2] != 0xFF || b[n - 1] != 0xD9) {
      throw InputError(source, "byte " + std::to_string(n),
                       "expected a complete JPEG file (truncated: no end-of-image marker)");
    }
  }
}

}  // namespace cpsim
