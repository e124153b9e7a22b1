#include "pipeline/heads/npy_io.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/json_io.h"

namespace cpsim {
namespace {

const char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicLen = 6;

[[noreturn]] void Fail(const std::string& source, const std::string& what) {
  throw InputError(source, "", "expected " + what);
}

// A minimal, strict parser of the Python literal numpy writes as the header:
// {'descr': '<f4', 'fortran_order': False, 'shape': (2, 3, 4), }
class HeaderParser {
 public:
  HeaderParser(const std::string& text, const std::string& source) : s_(text), src_(source) {}

  void Parse(std::string* descr, bool* fortran, std::vector<long long>* shape) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    Skip();
    Expect('{');
    while (true) {
      Skip();
      if (Peek() == '}') {
        ++i_;
        break;
      }
      const std::string key = String();
      Skip();
      Expect(':');
      Skip();
      if (key == "descr") {
        if (have_descr) Bad("the key 'descr' once");
        *descr = String();
        have_descr = true;
      } else if (key == "fortran_order") {
        if (have_fortran) Bad("the key 'fortran_order' once");
        *fortran = Bool();
        have_fortran = true;
      } else if (key == "shape") {
        if (have_shape) Bad("the key 'shape' once");
        *shape = Tuple();
        have_shape = true;
      } else {
        Bad("only the header keys 'descr', 'fortran_order', 'shape', got '" + key + "'");
      }
      Skip();
      if (Peek() == ',') {
        ++i_;
        continue;
      }
      Skip();
      Expect('}');
      break;
    }
    Skip();
    if (i_ != s_.size()) Bad("nothing after the header dict");
    if (!have_descr || !have_fortran || !have_shape)
      Bad("a header with 'descr', 'fortran_order' and 'shape'");
  }

 private:
  [[noreturn]] void Bad(const std::string& what) const {
    throw InputError(src_, "npy header", "expected " + what);
  }
  char Peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  void Skip() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\t')) ++i_;
  }
  void Expect(char c) {
    if (Peek() != c) Bad(std::string("'") + c + "' in the header dict");
    ++i_;
  }
  std::string String() {
    const char q = Peek();
    if (q != '\'' && q != '"') Bad("a quoted string in the header dict");
    ++i_;
    const size_t b = i_;
    while (i_ < s_.size() && s_[i_] != q) ++i_;
    if (i_ >= s_.size()) Bad("a closed string in the header dict");
    return s_.substr(b, i_++ - b);
  }
  bool Bool() {
    if (s_.compare(i_, 4, "True") == 0) {
      i_ += 4;
      return true;
    }
    if (s_.compare(i_, 5, "False") == 0) {
      i_ += 5;
      return false;
    }
    Bad("True or False for 'fortran_order'");
  }
  std::vector<long long> Tuple() {
    Expect('(');
    std::vector<long long> v;
    while (true) {
      Skip();
      if (Peek() == ')') {
        ++i_;
        break;
      }
      if (!std::isdigit(static_cast<unsigned char>(Peek()))) Bad("non-negative integers in 'shape'");
      long long x = 0;
      while (std::isdigit(static_cast<unsigned char>(Peek()))) {
        x = x * 10 + (s_[i_++] - '0');
        if (x > (1LL << 40)) Bad("a plausible size in 'shape'");
      }
      v.push_back(x);
      Skip();
      if (Peek() == ',') {
        ++i_;
        continue;
      }
      Skip();
      Expect(')');
      break;
    }
    return v;
  }

  const std::string& s_;
  const std::string& src_;
  size_t i_ = 0;
};

std::string ShapeText(const std::vector<long long>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  if (shape.size() == 1) s += ",";
  return s + ")";
}

}  // namespace

Tensor3f DecodeNpy(const std::string& bytes, const std::string& source) {
  if (bytes.size() < kMagicLen + 2 || std::memcmp(bytes.data(), kMagic, kMagicLen) != 0) {
    Fail(source, "a NumPy .npy file (magic \\x93NUMPY)");
  }
  const auto major = static_cast<unsigned char>(bytes[6]);
  const auto minor = static_cast<unsigned char>(bytes[7]);
  size_t header_len = 0, header_start = 0;
  if (major == 1 && minor == 0) {
    if (bytes.size() < 10) Fail(source, "a complete .npy preamble (file truncated)");
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    header_start = 10;
  } else if (major == 2 && minor == 0) {
    if (bytes.size() < 12) Fail(source, "a complete .npy preamble (file truncated)");
    header_len = 0;
    for (int k = 3; k >= 0; --k)
      header_len = (header_len << 8) | static_cast<unsigned char>(bytes[8 + static_cast<size_t>(k)]);
    header_start = 12;
  } else {
    Fail(source,
         ".npy format version 1.0 or 2.0, got " + std::to_string(major) + "." + std::to_string(minor));
  }
  if (bytes.size() < header_start + header_len) Fail(source, "a complete .npy header (file truncated)");
  const std::string header = bytes.substr(header_start, header_len);
  std::string descr;
  bool fortran = false;
  std::vector<long long> shape;
  HeaderParser(header, source).Parse(&descr, &fortran, &shape);
  if (descr != "<f4") {
    Fail(source, "dtype '<f4' (little-endian float32), got '" + descr + "'");
  }
  if (fortran) Fail(source, "C order (fortran_order False), got Fortran order");
  if (shape.size() != 3) Fail(source, "a 3-D array (C, H, W), got shape " + ShapeText(shape));
  for (long long s : shape) {
    if (s < 1 || s > 1 << 20) Fail(source, "positive sizes in shape, got " + ShapeText(shape));
  }
  const long long count = shape[0] * shape[1] * shape[2];
  if (count > (1LL << 31)) Fail(source, "at most 2^31 elements, got shape " + ShapeText(shape));
  const size_t data_start = header_start + header_len;
  const size_t want = static_cast<size_t>(count) * 4;
  const size_t have = bytes.size() - data_start;
  if (have < want) {
    Fail(source, std::to_string(want) + " data bytes for shape " + ShapeText(shape) + ", got " +
                     std::to_string(have) + " (file truncated)");
  }
  if (have > want) {
    Fail(source, std::to_string(want) + " data bytes for shape " + ShapeText(shape) + ", got " +
                     std::to_string(have) + " (trailing data)");
  }
  Tensor3f t(static_cast<int>(shape[0]), static_cast<int>(shape[1]), static_cast<int>(shape[2]));
  float* out = t.data();
  const auto* in = reinterpret_cast<const unsigned char*>(bytes.data() + data_start);
  for (size_t k = 0; k < static_cast<size_t>(count); ++k) {
    const std::uint32_t u =
        static_cast<std::uint32_t>(in[4 * k]) | (static_cast<std::uint32_t>(in[4 * k + 1]) << 8) |
        (static_cast<std::uint32_t>(in[4 * k + 2]) << 16) | (static_cast<std::uint32_t>(in[4 * k + 3]) << 24);
    float f;
    std::memcpy(&f, &u, 4);
    if (!std::isfinite(f)) {
      const size_t plane = static_cast<size_t>(shape[1] * shape[2]);
      throw InputError(source,
                       "element (" + std::to_string(k / plane) + ", " +
                           std::to_string((k % plane) / static_cast<size_t>(shape[2])) + ", " +
                           std::to_string(k % static_cast<size_t>(shape[2])) + ")",
                       "expected finite values, got " + std::string(std::isnan(f) ? "NaN" : "Inf"));
    }
    out[k] = f;
  }
  return t;
}

std::string EncodeNpy(const Tensor3f& t) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(t.channels()) +
                       ", " + std::to_string(t.height()) + ", " + std::to_string(t.width()) + "), }";
  // numpy pads so that magic + version + length + header is a multiple of 64.
  const size_t preamble = kMagicLen + 2 + 2;
  size_t total = preamble + header.size() + 1;
  const size_t padded = (total + 63) / 64 * 64;
  header.append(padded - total, ' ');
  header.push_back('\n');
  std::string out(kMagic, kMagicLen);
  out.push_back('\x01');
  out.push_back('\x00');
  out.push_back(static_cast<char>(header.size() & 0xff));
  out.push_back(static_cast<char>((header.size() >> 8) & 0xff));
  out += header;
  const size_t n = t.size();
  const size_t base = out.size();
  out.resize(base + 4 * n);
  const float* d = t.data();
  for (size_t k = 0; k < n; ++k) {
    std::uint32_t u;
    std::memcpy(&u, &d[k], 4);
    out[base + 4 * k] = static_cast<char>(u & 0xff);
    out[base + 4 * k + 1] = static_cast<char>((u >> 8) & 0xff);
    out[base + 4 * k + 2] = static_cast<char>((u >> 16) & 0xff);
    out[base + 4 * k + 3] = static_cast<char>((u >> 24) & 0xff);
  }
  return out;
}

Tensor3f ReadNpy(const std::filesystem::path& file) {
  return DecodeNpy(ReadFileBytes(file, kMaxNpyBytes, "an existing .npy file"), file.string());
}

void WriteNpy(const std::filesystem::path& file, const Tensor3f& tensor) {
  WriteFileAtomic(file, EncodeNpy(tensor));
}

Heads ReadHeadsNpy(const std::filesystem::path& dir, const std::optional<LetterboxTransform>& fallback) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    Fail(dir.string(), "a folder of head files (hm.npy, wh.npy, ...)");
  Heads h;
  const auto tjson = dir / "transform.json";
  if (std::filesystem::exists(tjson, ec)) {
    h.transform = LetterboxTransform::FromJson(ReadJsonFile(tjson), JsonPath(tjson.string()));
  } else if (fallback) {
    h.transform = *fallback;
  } else {
    Fail(tjson.string(), "this file (no default transform was given)");
  }
  for (int i = 0; i < kNumHeads; ++i) {
    const auto file = dir / (std::string(kHeadNames[static_cast<size_t>(i)]) + ".npy");
    Tensor3f t = ReadNpy(file);
    CheckHeadTensor(t, i, file.string());
    h.Get(i) = std::move(t);
  }
  h.Check(dir.string());
  return h;
}

void WriteHeadsNpy(const std::filesystem::path& dir, const Heads& heads) {
  heads.Check("heads to write");
  std::filesystem::create_directories(dir);
  for (int i = 0; i < kNumHeads; ++i) {
    WriteNpy(dir / (std::string(kHeadNames[static_cast<size_t>(i)]) + ".npy"), heads.Get(i));
  }
  WriteFileAtomic(dir / "transform.json", DumpJson(heads.transform.ToJson()));
}

}  // namespace cpsim
