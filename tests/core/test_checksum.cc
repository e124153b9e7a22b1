// CRC-32 of file contents (pipeline/core/checksum.h) against the standard check
// value and a bitwise implementation of the reflected polynomial 0xEDB88320
// written here, independent of zlib's table-driven one.
#include "pipeline/core/checksum.h"

#include <gtest/gtest.h>

#include <string>

#include "pipeline/core/random.h"

namespace cpsim {
namespace {

std::uint32_t BitwiseCrc32(const std::string& bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

TEST(Checksum, Crc32MatchesTheCheckValueAndABitwiseCrc) {
  EXPECT_EQ(Crc32("123456789"), 0xCBF43926u);  // the CRC-32 check value (ISO-HDLC)
  EXPECT_EQ(Crc32(""), 0u);
  Rng rng(7);
  for (int n : {1, 3, 64, 1000, 65537}) {
    std::string bytes(static_cast<size_t>(n), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.UniformInt(256));
    EXPECT_EQ(Crc32(bytes), BitwiseCrc32(bytes)) << n;
  }
}

TEST(Checksum, HexRoundTripsAndRefusesOtherText) {
  EXPECT_EQ(Crc32Hex(0xCBF43926u), "cbf43926");
  EXPECT_EQ(Crc32Hex(0u), "00000000");
  EXPECT_EQ(Crc32Hex(0xFFFFFFFFu), "ffffffff");
  for (std::uint32_t v : {0u, 1u, 0x0A0B0C0Du, 0xCBF43926u, 0xFFFFFFFFu})
    EXPECT_EQ(ParseCrc32Hex(Crc32Hex(v)), v);
  EXPECT_EQ(ParseCrc32Hex("CBF43926"), 0xCBF43926u);
  for (const char* bad : {"", "cbf4392", "cbf439260", "cbf4392g", " bf43926", "0xf43926", "-bf43926"}) {
    EXPECT_FALSE(ParseCrc32Hex(bad).has_value()) << bad;
  }
}

}  // namespace
}  // namespace cpsim
