// libFuzzer target: the .npy reader DecodeNpy (pipeline/heads/npy_io.h).
// Property on accepted input: the tensor is finite, and EncodeNpy then DecodeNpy
// reproduces it bit for bit (same shape, same float bits).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz/fuzz_util.h"
#include "pipeline/heads/npy_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz.npy";
  cpsim::fuzz::ExpectAcceptOrInputError(source, [&] {
    const cpsim::Tensor3f t = cpsim::DecodeNpy(bytes, source);
    if (t.channels() < 1 || t.height() < 1 || t.width() < 1) cpsim::fuzz::Finding("accepted an empty tensor");
    for (size_t k = 0; k < t.size(); ++k) {
      if (!std::isfinite(t.data()[k])) cpsim::fuzz::Finding("accepted a non-finite value");
    }
    const cpsim::Tensor3f u = cpsim::DecodeNpy(cpsim::EncodeNpy(t), "round trip");
    if (u.channels() != t.channels() || u.height() != t.height() || u.width() != t.width() ||
        std::memcmp(u.data(), t.data(), 4 * t.size()) != 0) {
      cpsim::fuzz::Finding("EncodeNpy(DecodeNpy(x)) does not decode to the same tensor");
    }
  });
  return 0;
}
