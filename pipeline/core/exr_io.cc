#include "pipeline/core/exr_io.h"

#include <algorithm>
#include <cstddef>
#include <cstring>

#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>

#include "pipeline/core/camera.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"

namespace cpsim {

const ExrChannel* ExrImage::Find(const std::string& name) const {
  for (const auto& c : channels) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

namespace {

// An OpenEXR output stream into memory: the file is encoded completely, then
// written through WriteFileAtomic, whose every write and close is checked.
// (Imf::OutputFile writing to a file itself reports nothing when the final
// flush in its destructor fails - on a full disk that left an empty or
// truncated file under its final name.)
class MemoryOStream : public Imf::OStream {
 public:
  MemoryOStream() : Imf::OStream("memory") {}
  void write(const char c[], int n) override {
    if (pos_ + n > bytes_.size()) bytes_.resize(pos_ + n);
    std::copy(c, c + n, bytes_.begin() + static_cast<std::ptrdiff_t>(pos_));
    pos_ += static_cast<size_t>(n);
  }
  uint64_t tellp() override { return pos_; }
  void seekp(uint64_t pos) override { pos_ = static_cast<size_t>(pos); }
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
  size_t pos_ = 0;
};

// An OpenEXR input stream over bytes in memory (a file read with the bounded
// reader, or an asset compiled into the binary).
class MemoryIStream : public Imf::IStream {
 public:
  MemoryIStream(const char* data, std::size_t size, const std::string& name)
      : Imf::IStream(name.c_str()), data_(data), size_(size) {}
  bool read(char c[], int n) override {
    if (n < 0 || pos_ + static_cast<std::size_t>(n) > size_) {
      throw IEX_NAMESPACE::InputExc("unexpected end of the EXR data");
    }
    std::memcpy(c, data_ + pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return pos_ < size_;
  }
  uint64_t tellg() override { return pos_; }
  void seekg(uint64_t pos) override { pos_ = std::min<std::size_t>(static_cast<std::size_t>(pos), size_); }
  void clear() override {}

 private:
  const char* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace

std::string EncodeExr(const ExrImage& image, const std::string& what) {
  CPSIM_CHECK(image.width > 0 && image.height > 0, "WriteExr: empty image");
  const size_t n = static_cast<size_t>(image.width) * image.height;
  MemoryOStream stream;
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = image.compress ? Imf::ZIP_COMPRESSION : Imf::NO_COMPRESSION;
    Imf::FrameBuffer fb;
    for (const auto& c : image.channels) {
      const bool is_float = c.type == ExrChannel::Type::kFloat;
      CPSIM_CHECK((is_float ? c.f.size() : c.u.size()) == n, "WriteExr: channel size mismatch: " + c.name);
      header.channels().insert(c.name, Imf::Channel(is_float ? Imf::FLOAT : Imf::UINT));
      char* base = is_float ? reinterpret_cast<char*>(const_cast<float*>(c.f.data()))
                            : reinterpret_cast<char*>(const_cast<std::uint32_t*>(c.u.data()));
      const size_t elem = is_float ? sizeof(float) : sizeof(std::uint32_t);
      fb.insert(c.name, Imf::Slice(is_float ? Imf::FLOAT : Imf::UINT, base, elem, elem * image.width));
    }
    // Scoped: the destructor writes the line offset table.
    Imf::OutputFile out(stream, header, 1);
    out.setFrameBuffer(fb);
    out.writePixels(image.height);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(what, "", std::string("an encodable EXR image (") + e.what() + ")");
  }
  return stream.bytes();
}

void WriteExr(const std::filesystem::path& file, const ExrImage& image) {
  WriteFileAtomic(file, EncodeExr(image, file.string()));
}

ExrImage ReadExr(const std::filesystem::path& file) {
  const std::string bytes = ReadFileBytes(file, kMaxImageBytes, "an existing OpenEXR file");
  return DecodeExr(bytes.data(), bytes.size(), file.string());
}

ExrImage DecodeExr(const void* data, std::size_t size, const std::string& what) {
  try {
    MemoryIStream stream(static_cast<const char*>(data), size, what);
    Imf::InputFile in(stream, 1);
    const Imath::Box2i dw = in.header().dataWindow();
    const long long w = static_cast<long long>(dw.max.x) - dw.min.x + 1;
    const long long h = static_cast<long long>(dw.max.y) - dw.min.y + 1;
    if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide || w * h > kMaxImagePixels) {
      throw InputError(what, "dataWindow",
                       "an image of at most " + std::to_string(kMaxImagePixels) + " pixels");
    }
    ExrImage image;
    image.width = static_cast<int>(w);
    image.height = static_cast<int>(h);
    const size_t n = static_cast<size_t>(w * h);
    Imf::FrameBuffer fb;
    for (auto it = in.header().channels().begin(); it != in.header().channels().end(); ++it) {
      ExrChannel c;
      c.name = it.name();
      const bool is_uint = it.channel().type == Imf::UINT;
      c.type = is_uint ? ExrChannel::Type::kUint : ExrChannel::Type::kFloat;
      if (is_uint)
        c.u.assign(n, 0);
      else
        c.f.assign(n, 0.0f);
      image.channels.push_back(std::move(c));
    }
    for (auto& c : image.channels) {
      const bool is_uint = c.type == ExrChannel::Type::kUint;
      const size_t elem = is_uint ? sizeof(std::uint32_t) : sizeof(float);
      char* base = is_uint ? reinterpret_cast<char*>(c.u.data()) : reinterpret_cast<char*>(c.f.data());
      // Shift so that the data window's origin maps to element 0.
      base -= (static_cast<long long>(dw.min.x) + static_cast<long long>(dw.min.y) * w) *
              static_cast<long long>(elem);
      fb.insert(c.name,
                Imf::Slice(is_uint ? Imf::UINT : Imf::FLOAT, base, elem, elem * static_cast<size_t>(w)));
    }
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
    return image;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(what, "", std::string("a valid OpenEXR file (") + e.what() + ")");
  }
}

std::vector<float> ReadExrFloatChannel(const std::filesystem::path& file, const std::string& name, int* width,
                                       int* height) {
  ExrImage image = ReadExr(file);
  if (width) *width = image.width;
  if (height) *height = image.height;
  return TakeFloatChannel(image, name, file.string());
}

std::vector<float> TakeFloatChannel(ExrImage& image, const std::string& name, const std::string& what) {
  for (auto& c : image.channels) {
    if (c.name == name && c.type == ExrChannel::Type::kFloat) return std::move(c.f);
  }
  throw InputError(what, "channel '" + name + "'", "a float channel named " + name);
}

}  // namespace cpsim
