// CRC-32 of file contents (zlib's crc32: the polynomial of PNG, gzip and
// Ethernet), recorded in a frame's annotation for each of its image files so
// that a file replaced or changed after cpsim wrote it (another frame's picture
// of the same size, a re-encoded PNG) is refused where it is read, never taken
// for the frame's own (docs/formats.md, "image.crc32").
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace cpsim {

// The CRC-32 of `bytes` (CRC-32 of "123456789" is 0xcbf43926).
std::uint32_t Crc32(std::string_view bytes);

// Eight lowercase hexadecimal digits ("cbf43926").
std::string Crc32Hex(std::uint32_t crc);
// The value of exactly eight hexadecimal digits (either case), else nullopt.
std::optional<std::uint32_t> ParseCrc32Hex(std::string_view text);

}  // namespace cpsim
