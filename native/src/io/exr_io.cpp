// OpenEXR I/O. The library is isolated here (as pbrt-v4's Image::WriteEXR does): every call into
// it runs inside guarded(), which turns its Iex and std exceptions into hs::Error with the path.
#include "io/exr_io.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <limits>
#include <new>
#include <string>
#include <unordered_set>
#include <utility>
#include <vector>

#include <Iex.h>
#include <ImathBox.h>
#include <ImfChannelList.h>
#include <ImfCompression.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineInputFile.h>
#include <ImfDeepScanLineOutputFile.h>
#include <ImfDoubleAttribute.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <ImfIntAttribute.h>
#include <ImfName.h>
#include <ImfOutputFile.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfTestFile.h>
#include <half.h>

#include "core/error.h"
#include "io/atomic_file.h"

namespace hs::io {
namespace {

// OpenEXR's UINT slices are unsigned int; DeepImage offsets and counts are uint32_t.
static_assert(sizeof(unsigned int) == sizeof(uint32_t), "OpenEXR UINT must be 32-bit");

// Attributes the format writes itself (required header fields and the multi-part / deep ones).
// Refused on write, where a user value would clash with the library's, and skipped on read so
// that attributes round-trip unchanged.
bool is_reserved_attribute(const std::string& name) {
  static const char* const kReserved[] = {
      "channels",         "compression",        "dataWindow",        "displayWindow", "lineOrder",
      "pixelAspectRatio", "screenWindowCenter", "screenWindowWidth", "tiles",         "type",
      "version",          "chunkCount"};
  return std::any_of(std::begin(kReserved), std::end(kReserved), [&](const char* r) { return name == r; });
}

std::string quoted(const std::string& path) { return "'" + path + "'"; }

// Every message names the function and the file: "write_exr: '/out/a.exr': duplicate channel 'R'".
[[noreturn]] void fail_at(Status status, const char* function, const std::string& path,
                          const std::string& what) {
  fail(status, std::string(function) + ": " + quoted(path) + ": " + what);
}

// An in-memory OStream: OpenEXR encodes the whole file here, then write_file_atomically puts it
// on disk (a temporary file renamed into place), so every byte written is checked and a failing
// write never leaves a truncated EXR over a good one. OpenEXR's own file stream cannot promise
// that: its destructor writes the offset table and swallows errors.
class MemoryOStream final : public Imf::OStream {
 public:
  MemoryOStream() : Imf::OStream("memory") {}
  void write(const char c[], int n) override {
    if (n <= 0) return;
    if (position_ + size_t(n) > bytes_.size()) bytes_.resize(position_ + size_t(n));
    std::memcpy(bytes_.data() + position_, c, size_t(n));
    position_ += size_t(n);
  }
  uint64_t tellp() override { return position_; }
  void seekp(uint64_t pos) override { position_ = size_t(pos); }
  const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
  size_t position_ = 0;
};

// Runs `body` and converts anything OpenEXR (or the allocator) throws into hs::Error.
// Our own hs::Error passes through untouched.
template <class Body>
auto guarded(const char* function, const char* action, const std::string& path, Body&& body)
    -> decltype(body()) {
  const std::string where = std::string(function) + ": cannot " + action + " " + quoted(path) + ": ";
  try {
    return body();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    fail(Status::OutOfMemory, where + "out of memory");
  } catch (const Iex::BaseExc& e) {
    fail(Status::Io, where + e.what());
  } catch (const std::exception& e) {
    fail(Status::Io, where + e.what());
  } catch (...) {
    fail(Status::Internal, where + "unknown exception from OpenEXR");
  }
}

void check_size(const char* function, const std::string& path, int width, int height) {
  if (width < 1 || width > kMaxImageDimension || height < 1 || height > kMaxImageDimension) {
    fail_at(Status::InvalidArgument, function, path,
            "size " + std::to_string(width) + " x " + std::to_string(height) + " outside [1, " +
                std::to_string(kMaxImageDimension) + "]");
  }
}

// Imf::Name silently truncates longer names, which would merge distinct names.
void check_name(const char* function, const std::string& path, const std::string& kind,
                const std::string& name) {
  if (name.empty()) fail_at(Status::InvalidArgument, function, path, "empty " + kind);
  if (name.size() > size_t(Imf::Name::MAX_LENGTH)) {
    fail_at(Status::InvalidArgument, function, path,
            kind + " '" + name.substr(0, 32) + "...' longer than " + std::to_string(Imf::Name::MAX_LENGTH) +
                " characters");
  }
}

void check_attributes(const char* function, const std::string& path,
                      const std::vector<ExrAttribute>& attributes) {
  std::unordered_set<std::string> seen;
  for (const ExrAttribute& attribute : attributes) {
    check_name(function, path, "attribute name", attribute.name);
    if (is_reserved_attribute(attribute.name)) {
      fail_at(Status::InvalidArgument, function, path,
              "attribute name '" + attribute.name + "' is reserved by the EXR format");
    }
    if (!seen.insert(attribute.name).second) {
      fail_at(Status::InvalidArgument, function, path, "duplicate attribute '" + attribute.name + "'");
    }
  }
}

void add_attributes(Imf::Header& header, const std::vector<ExrAttribute>& attributes) {
  for (const ExrAttribute& attribute : attributes) {
    if (const auto* s = std::get_if<std::string>(&attribute.value)) {
      header.insert(attribute.name, Imf::StringAttribute(*s));
    } else if (const auto* d = std::get_if<double>(&attribute.value)) {
      header.insert(attribute.name, Imf::DoubleAttribute(*d));
    } else {
      header.insert(attribute.name, Imf::IntAttribute(std::get<int>(attribute.value)));
    }
  }
}

std::vector<ExrAttribute> read_attributes(const Imf::Header& header) {
  std::vector<ExrAttribute> attributes;
  for (Imf::Header::ConstIterator it = header.begin(); it != header.end(); ++it) {
    const std::string name = it.name();
    if (is_reserved_attribute(name)) continue;
    const Imf::Attribute& attribute = it.attribute();
    if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&attribute)) {
      attributes.push_back({name, s->value()});
    } else if (const auto* d = dynamic_cast<const Imf::DoubleAttribute*>(&attribute)) {
      attributes.push_back({name, d->value()});
    } else if (const auto* f = dynamic_cast<const Imf::FloatAttribute*>(&attribute)) {
      attributes.push_back({name, double(f->value())});
    } else if (const auto* i = dynamic_cast<const Imf::IntAttribute*>(&attribute)) {
      attributes.push_back({name, i->value()});
    }
  }
  return attributes;
}

// Width and height of a file's data window, refused outside [1, kMaxImageDimension] before anything
// is allocated (64-bit arithmetic: a corrupt window may span more than INT_MAX).
std::pair<int, int> data_window_size(const char* function, const std::string& path,
                                     const Imath::Box2i& window) {
  const int64_t width = int64_t(window.max.x) - window.min.x + 1;
  const int64_t height = int64_t(window.max.y) - window.min.y + 1;
  if (width < 1 || width > kMaxImageDimension || height < 1 || height > kMaxImageDimension) {
    fail_at(Status::Io, function, path,
            "data window " + std::to_string(width) + " x " + std::to_string(height) + " outside [1, " +
                std::to_string(kMaxImageDimension) + "]");
  }
  return {int(width), int(height)};
}

void check_read_budget(const char* function, const std::string& path, double bytes, size_t max_bytes) {
  if (bytes > double(max_bytes))
    fail_at(Status::OutOfMemory, function, path,
            "decoding needs " + std::to_string(uint64_t(bytes / 1048576.0 + 0.5)) + " MB, above the reader's limit of " +
                std::to_string(max_bytes >> 20) + " MB");
}

void check_not_subsampled(const char* function, const std::string& path, const std::string& name,
                          const Imf::Channel& channel) {
  if (channel.xSampling != 1 || channel.ySampling != 1) {
    fail_at(Status::Unsupported, function, path,
            "channel '" + name + "' is subsampled, which is not supported");
  }
}

// Base pointer for a slice over a width-wide array whose first element is the data window's
// top-left pixel: OpenEXR addresses pixel (x, y) at base + x * xStride + y * yStride in file
// coordinates. Integer arithmetic, as Slice::Make does, since the base may lie outside the array.
template <class T>
char* window_base(T* first, const Imath::Box2i& window, int width) {
  const int64_t offset = (int64_t(window.min.x) + int64_t(window.min.y) * width) * int64_t(sizeof(T));
  return reinterpret_cast<char*>(reinterpret_cast<intptr_t>(first) - intptr_t(offset));
}

void check_deep_image(const std::string& path, const DeepImage& image) {
  constexpr const char* kFn = "write_deep_exr";
  const auto bad = [&](const std::string& message) { fail_at(Status::InvalidArgument, kFn, path, message); };
  const size_t pixels = size_t(image.width) * size_t(image.height);
  const std::vector<uint32_t>& offsets = image.sample_offsets;
  if (offsets.size() != pixels + 1) {
    bad("sample_offsets has " + std::to_string(offsets.size()) +
        " entries, expected width * height + 1 = " + std::to_string(pixels + 1));
  }
  if (offsets[0] != 0) bad("sample_offsets[0] is " + std::to_string(offsets[0]) + ", expected 0");
  for (size_t i = 0; i < pixels; ++i) {
    if (offsets[i + 1] < offsets[i]) bad("sample_offsets decrease at pixel " + std::to_string(i));
  }
  const size_t samples = offsets[pixels];
  if (image.z.size() != samples || image.z_back.size() != samples || image.alpha.size() != samples) {
    bad("sample_offsets end at " + std::to_string(samples) + " but z, z_back, alpha have " +
        std::to_string(image.z.size()) + ", " + std::to_string(image.z_back.size()) + ", " +
        std::to_string(image.alpha.size()) + " entries");
  }
  for (size_t i = 0; i < pixels; ++i) {
    const std::string pixel = " (pixel " + std::to_string(i % size_t(image.width)) + ", " +
                              std::to_string(i / size_t(image.width)) + ")";
    for (size_t s = offsets[i]; s < offsets[i + 1]; ++s) {
      const std::string sample = "sample " + std::to_string(s) + pixel;
      // Compositing sorts and merges samples by depth: a NaN or infinite front depth has no place.
      if (!std::isfinite(image.z[s])) bad(sample + ": Z is not finite");
      if (!(image.z_back[s] >= image.z[s])) bad(sample + ": ZBack is NaN or less than Z");
      if (!(image.alpha[s] >= 0.0f && image.alpha[s] <= 1.0f)) bad(sample + ": A outside [0, 1]");
      if (s > offsets[i] && image.z[s] < image.z[s - 1]) bad(sample + ": samples not sorted by Z");
    }
  }
}

}  // namespace

void write_exr(const std::string& path, const FlatImage& image,
               const std::vector<std::string>& half_channels) {
  constexpr const char* kFn = "write_exr";
  check_size(kFn, path, image.width, image.height);
  if (image.channels.empty()) fail_at(Status::InvalidArgument, kFn, path, "no channels");
  const size_t pixels = size_t(image.width) * size_t(image.height);
  std::unordered_set<std::string> names;
  for (const ImageChannel& channel : image.channels) {
    check_name(kFn, path, "channel name", channel.name);
    if (!names.insert(channel.name).second) {
      fail_at(Status::InvalidArgument, kFn, path, "duplicate channel '" + channel.name + "'");
    }
    if (channel.pixels.size() != pixels) {
      fail_at(Status::InvalidArgument, kFn, path,
              "channel '" + channel.name + "' has " + std::to_string(channel.pixels.size()) +
                  " pixels, expected " + std::to_string(pixels));
    }
  }
  const std::unordered_set<std::string> halves(half_channels.begin(), half_channels.end());
  for (const std::string& name : halves) {
    if (names.count(name) == 0) {
      fail_at(Status::InvalidArgument, kFn, path,
              "half channel '" + name + "' is not a channel of the image");
    }
  }
  check_attributes(kFn, path, image.attributes);

  guarded(kFn, "write", path, [&] {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    add_attributes(header, image.attributes);
    Imf::FrameBuffer frame_buffer;
    // OutputFile converts nothing (a slice's type must equal its channel's), so half channels are
    // converted here (Imath rounds to nearest even; NaN and Inf stay NaN and Inf).
    std::vector<std::vector<half>> half_pixels;
    half_pixels.reserve(halves.size());
    for (const ImageChannel& channel : image.channels) {
      const size_t width = size_t(image.width);
      if (halves.count(channel.name) != 0) {
        header.channels().insert(channel.name, Imf::Channel(Imf::HALF));
        half_pixels.emplace_back(channel.pixels.begin(), channel.pixels.end());
        char* base = reinterpret_cast<char*>(half_pixels.back().data());
        frame_buffer.insert(channel.name, Imf::Slice(Imf::HALF, base, sizeof(half), sizeof(half) * width));
      } else {
        header.channels().insert(channel.name, Imf::Channel(Imf::FLOAT));
        // The const_cast is safe: OutputFile only reads the frame buffer.
        char* base = reinterpret_cast<char*>(const_cast<float*>(channel.pixels.data()));
        frame_buffer.insert(channel.name, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * width));
      }
    }
    MemoryOStream stream;
    {
      Imf::OutputFile file(stream, header);
      file.setFrameBuffer(frame_buffer);
      file.writePixels(image.height);
    }  // the destructor writes the line offsets
    write_file_atomically(kFn, path, stream.bytes().data(), stream.bytes().size());
  });
}

namespace {

// The size of a value of each fixed-size attribute type of OpenEXR 3.1 (its TypedAttribute reads
// exactly this many bytes, whatever the size field says); -1 for a type not listed.
int fixed_attribute_size(const std::string& type) {
  static const std::pair<const char*, int> kSizes[] = {
      {"box2i", 16}, {"box2f", 16}, {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
      {"double", 8}, {"envmap", 1}, {"float", 4}, {"int", 4}, {"keycode", 28}, {"lineOrder", 1},
      {"m33f", 36}, {"m33d", 72}, {"m44f", 64}, {"m44d", 128}, {"rational", 8}, {"tiledesc", 9},
      {"timecode", 8}, {"v2i", 8}, {"v2f", 8}, {"v2d", 16}, {"v3i", 12}, {"v3f", 12}, {"v3d", 24}};
  for (const auto& [name, size] : kSizes)
    if (type == name) return size;
  return -1;
}

// OpenEXR allocates each header attribute at the size the file claims before it reads the value,
// so a 2 KB file can make it allocate gigabytes (found by fuzz_exr). The headers are walked here
// first and every attribute whose claimed size runs past the end of the file is refused, as the
// hair readers check counts against the file size. Only the header layout is read (magic,
// version, then per part: name\0 type\0 int32 size, value, ..., a terminating \0).
// The walk must follow the path OpenEXR takes through the header, and OpenEXR does not always
// skip `size` bytes: it reads a fixed-size type at its own size and a channel list up to its
// terminating NUL, then goes on from there. A size field that disagrees with the value sent
// OpenEXR past the walk into bytes the walk never checked (a 667-byte file made it allocate and
// clear 1.6 GB; found by fuzz_exr). Such a header is corrupt and is refused: a fixed-size type
// must claim its size, a channel list must end exactly at its size, a preview must hold
// 8 + 4 * width * height bytes.
// OpenEXR's constructors also allocate tables per row of the data window (offsets, sample counts)
// before anything is decoded: a 530-byte file with a 51-million-row window took 6 s and 480 MB
// there (fuzz_exr). The window is therefore checked against the decode budget here, at 4 bytes a
// pixel (one float channel, or one deep sample count: the least either reader then allocates).
void check_exr_header_sizes(const char* function, const std::string& path, size_t max_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return;  // OpenEXR reports the missing file with its reason
  std::vector<unsigned char> head(size_t(1) << 16);
  const size_t got = std::fread(head.data(), 1, head.size(), f);
  std::fseek(f, 0, SEEK_END);
  const long file_size = std::ftell(f);
  std::fclose(f);
  if (got < 8 || file_size < 0) return;  // too short to be an EXR: OpenEXR says so
  head.resize(got);
  const uint32_t magic = uint32_t(head[0]) | uint32_t(head[1]) << 8 | uint32_t(head[2]) << 16 | uint32_t(head[3]) << 24;
  if (magic != 20000630u) return;  // not an EXR: OpenEXR's message names that
  const bool multipart = (head[5] & 0x10) != 0;  // version bit 12
  size_t at = 8;
  const auto read_string = [&](std::string& out) {
    out.clear();
    while (at < head.size() && head[at] != 0 && out.size() <= 256) out.push_back(char(head[at++]));
    if (at >= head.size() || out.size() > 256) return false;
    ++at;  // the NUL
    return true;
  };
  for (int part = 0; part < 1024; ++part) {
    bool empty_header = true;
    for (;;) {
      std::string name, type;
      if (!read_string(name)) return;  // past what was read: OpenEXR checks the rest
      if (name.empty()) break;         // end of this header
      empty_header = false;
      if (!read_string(type) || at + 4 > head.size()) return;
      const int32_t size = int32_t(uint32_t(head[at]) | uint32_t(head[at + 1]) << 8 | uint32_t(head[at + 2]) << 16 |
                                   uint32_t(head[at + 3]) << 24);
      at += 4;
      if (size < 0 || uint64_t(at) + uint64_t(size) > uint64_t(file_size))
        fail_at(Status::Io, function, path,
                "header attribute '" + name + "' claims " + std::to_string(size) + " bytes; the file has " +
                    std::to_string(file_size) + " (corrupt or truncated)");
      const auto corrupt = [&](const std::string& why) {
        fail_at(Status::Io, function, path, "header attribute '" + name + "' of type " + type + " " + why + " (corrupt)");
      };
      const int fixed = fixed_attribute_size(type);
      if (fixed >= 0 && size != fixed)
        corrupt("claims " + std::to_string(size) + " bytes; the type has " + std::to_string(fixed));
      if (type == "chlist") {  // channels: name\0 and 16 bytes each, then a NUL
        size_t c = at;
        for (;;) {
          if (c >= head.size()) return;  // past what was read: OpenEXR checks the rest
          if (head[c] == 0) break;
          size_t n = 0;
          while (c < head.size() && head[c] != 0 && n <= 256) ++c, ++n;
          c += 1 + 16;
          if (c > at + size_t(size)) corrupt("runs past its size " + std::to_string(size));
        }
        if (c + 1 != at + size_t(size))
          corrupt("claims " + std::to_string(size) + " bytes; its channels take " + std::to_string(c + 1 - at));
      } else if (type == "preview") {  // width, height (uint32), then 4 bytes per pixel
        if (size < 8) corrupt("claims " + std::to_string(size) + " bytes, less than its 8-byte size header");
        if (at + 8 > head.size()) return;
        const auto u32 = [&](size_t i) {
          return uint64_t(head[i]) | uint64_t(head[i + 1]) << 8 | uint64_t(head[i + 2]) << 16 | uint64_t(head[i + 3]) << 24;
        };
        if (8 + 4 * u32(at) * u32(at + 4) != uint64_t(size))
          corrupt("of " + std::to_string(u32(at)) + "x" + std::to_string(u32(at + 4)) + " pixels claims " +
                  std::to_string(size) + " bytes");
      }
      if (name == "dataWindow" && type == "box2i" && at + 16 <= head.size()) {
        const auto i32 = [&](size_t i) {
          return int64_t(int32_t(uint32_t(head[i]) | uint32_t(head[i + 1]) << 8 | uint32_t(head[i + 2]) << 16 |
                                 uint32_t(head[i + 3]) << 24));
        };
        const int64_t width = i32(at + 8) - i32(at) + 1, height = i32(at + 12) - i32(at + 4) + 1;
        const double least = double(width) * double(height) * 4.0;
        if (width > 0 && height > 0 && least > double(max_bytes))
          fail_at(Status::OutOfMemory, function, path,
                  "the data window of " + std::to_string(width) + " x " + std::to_string(height) + " pixels needs at least " +
                      std::to_string(uint64_t(least / 1048576.0 + 0.5)) + " MB to decode, above the reader's limit of " +
                      std::to_string(max_bytes >> 20) + " MB");
      }
      at += size_t(size);
      if (at > head.size()) return;
    }
    if (!multipart || empty_header) return;
  }
}

}  // namespace

FlatImage read_exr(const std::string& path, size_t max_bytes) {
  constexpr const char* kFn = "read_exr";
  check_exr_header_sizes(kFn, path, max_bytes);
  return guarded(kFn, "read", path, [&] {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    if (header.hasType() && Imf::isDeepData(header.type())) {
      fail_at(Status::Unsupported, kFn, path, "is a deep EXR (use read_deep_exr)");
    }
    const Imath::Box2i window = header.dataWindow();
    const std::pair<int, int> size = data_window_size(kFn, path, window);
    const int width = size.first, height = size.second;
    // Checked before allocating: a truncated file's missing scanlines would only fail in readPixels.
    if (!file.isComplete()) fail_at(Status::Io, kFn, path, "truncated (pixels missing)");

    FlatImage image;
    image.width = width;
    image.height = height;
    const size_t pixels = size_t(width) * size_t(height);
    size_t channel_count = 0;
    for (Imf::ChannelList::ConstIterator it = header.channels().begin(); it != header.channels().end(); ++it)
      ++channel_count;
    check_read_budget(kFn, path, double(pixels) * double(channel_count) * sizeof(float), max_bytes);
    for (Imf::ChannelList::ConstIterator it = header.channels().begin(); it != header.channels().end();
         ++it) {
      check_not_subsampled(kFn, path, it.name(), it.channel());
      image.channels.push_back({it.name(), std::vector<float>(pixels)});
    }
    Imf::FrameBuffer frame_buffer;
    for (ImageChannel& channel : image.channels) {
      frame_buffer.insert(channel.name, Imf::Slice::Make(Imf::FLOAT, channel.pixels.data(), window,
                                                         sizeof(float), sizeof(float) * size_t(width)));
    }
    file.setFrameBuffer(frame_buffer);
    file.readPixels(window.min.y, window.max.y);
    image.attributes = read_attributes(header);
    return image;
  });
}

void write_deep_exr(const std::string& path, const DeepImage& image) {
  constexpr const char* kFn = "write_deep_exr";
  check_size(kFn, path, image.width, image.height);
  check_deep_image(path, image);
  check_attributes(kFn, path, image.attributes);

  guarded(kFn, "write", path, [&] {
    Imf::Header header(image.width, image.height);
    header.setType(Imf::DEEPSCANLINE);
    // OpenEXR 3.1 allows only NONE, RLE and ZIPS for deep data; ZIPS is zlib one scanline at a time.
    header.compression() = Imf::ZIPS_COMPRESSION;
    header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    header.channels().insert("ZBack", Imf::Channel(Imf::FLOAT));
    header.channels().insert("A", Imf::Channel(Imf::FLOAT));
    add_attributes(header, image.attributes);

    // Deep slices address a per-pixel array of pointers to each pixel's first sample.
    // The const_casts are safe: the output file only reads through them.
    const size_t pixels = size_t(image.width) * size_t(image.height);
    std::vector<unsigned int> counts(pixels);
    std::vector<float*> z(pixels), z_back(pixels), alpha(pixels);
    for (size_t i = 0; i < pixels; ++i) {
      const uint32_t first = image.sample_offsets[i];
      counts[i] = image.sample_offsets[i + 1] - first;
      z[i] = const_cast<float*>(image.z.data()) + first;
      z_back[i] = const_cast<float*>(image.z_back.data()) + first;
      alpha[i] = const_cast<float*>(image.alpha.data()) + first;
    }
    const size_t width = size_t(image.width);
    Imf::DeepFrameBuffer frame_buffer;
    frame_buffer.insertSampleCountSlice(Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()),
                                                   sizeof(unsigned int), sizeof(unsigned int) * width));
    const auto deep_slice = [&](std::vector<float*>& pointers) {
      return Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(pointers.data()), sizeof(float*),
                            sizeof(float*) * width, sizeof(float));
    };
    frame_buffer.insert("Z", deep_slice(z));
    frame_buffer.insert("ZBack", deep_slice(z_back));
    frame_buffer.insert("A", deep_slice(alpha));
    MemoryOStream stream;
    {
      Imf::DeepScanLineOutputFile file(stream, header);
      file.setFrameBuffer(frame_buffer);
      file.writePixels(image.height);
    }
    write_file_atomically(kFn, path, stream.bytes().data(), stream.bytes().size());
  });
}

DeepImage read_deep_exr(const std::string& path, size_t max_bytes) {
  constexpr const char* kFn = "read_deep_exr";
  check_exr_header_sizes(kFn, path, max_bytes);
  return guarded(kFn, "read", path, [&] {
    // A flat file would fail in DeepScanLineInputFile as if corrupt ("no type attribute"); the
    // magic and version flags tell the two apart. Missing or damaged files fall through to its Io.
    bool tiled = false, deep = false;
    if (Imf::isOpenExrFile(path.c_str(), tiled, deep) && !deep) {
      fail_at(Status::Unsupported, kFn, path, "is a flat EXR (use read_exr)");
    }
    Imf::DeepScanLineInputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i window = header.dataWindow();
    // Plain ints, not a structured binding: C++17 lambdas cannot capture those.
    const std::pair<int, int> size = data_window_size(kFn, path, window);
    const int width = size.first, height = size.second;
    const Imf::ChannelList& channels = header.channels();
    for (const char* required : {"Z", "A"}) {
      if (channels.findChannel(required) == nullptr) {
        fail_at(Status::Unsupported, kFn, path, "no " + std::string(required) + " channel");
      }
    }
    const bool has_z_back = channels.findChannel("ZBack") != nullptr;
    for (Imf::ChannelList::ConstIterator it = channels.begin(); it != channels.end(); ++it) {
      check_not_subsampled(kFn, path, it.name(), it.channel());
    }
    if (!file.isComplete()) fail_at(Status::Io, kFn, path, "truncated (pixels missing)");

    const size_t pixels = size_t(width) * size_t(height);
    check_read_budget(kFn, path, double(pixels) * (sizeof(unsigned int) + 3 * sizeof(float*) + sizeof(uint32_t)),
                      max_bytes);
    std::vector<unsigned int> counts(pixels);
    std::vector<float*> z(pixels), z_back(pixels), alpha(pixels);
    Imf::DeepFrameBuffer frame_buffer;
    frame_buffer.insertSampleCountSlice(Imf::Slice(Imf::UINT, window_base(counts.data(), window, width),
                                                   sizeof(unsigned int),
                                                   sizeof(unsigned int) * size_t(width)));
    const auto deep_slice = [&](std::vector<float*>& pointers) {
      return Imf::DeepSlice(Imf::FLOAT, window_base(pointers.data(), window, width), sizeof(float*),
                            sizeof(float*) * size_t(width), sizeof(float));
    };
    frame_buffer.insert("Z", deep_slice(z));
    if (has_z_back) frame_buffer.insert("ZBack", deep_slice(z_back));
    frame_buffer.insert("A", deep_slice(alpha));
    file.setFrameBuffer(frame_buffer);
    file.readPixelSampleCounts(window.min.y, window.max.y);

    DeepImage image;
    image.width = width;
    image.height = height;
    image.sample_offsets.resize(pixels + 1);
    uint64_t total = 0;
    for (size_t i = 0; i < pixels; ++i) {
      total += counts[i];
      // DeepImage indexes samples with 32-bit offsets.
      if (total > std::numeric_limits<uint32_t>::max()) {
        fail_at(Status::Unsupported, kFn, path, "more than 2^32 - 1 samples");
      }
      image.sample_offsets[i + 1] = uint32_t(total);
    }
    check_read_budget(kFn, path, double(pixels) * 32.0 + double(total) * 3.0 * sizeof(float), max_bytes);
    image.z.resize(total);
    image.z_back.resize(has_z_back ? total : 0);
    image.alpha.resize(total);
    // The frame buffer holds the pointer arrays' addresses; their contents are read by readPixels.
    for (size_t i = 0; i < pixels; ++i) {
      const uint32_t first = image.sample_offsets[i];
      z[i] = image.z.data() + first;
      if (has_z_back) z_back[i] = image.z_back.data() + first;
      alpha[i] = image.alpha.data() + first;
    }
    file.readPixels(window.min.y, window.max.y);
    // Without ZBack every sample is a point sample: ZBack = Z ("Interpreting Deep Pixels").
    if (!has_z_back) image.z_back = image.z;
    image.attributes = read_attributes(header);
    return image;
  });
}

}  // namespace hs::io
