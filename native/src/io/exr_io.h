// OpenEXR output and input: flat scanline images (the render's channels) and deep scanline images
// (per-pixel hair samples for compositing). exr_io.cpp is the only file that includes OpenEXR
// headers, so the library's types and exceptions never leak into the rest of the project.
//
// Errors (all hs::Error):
//   Status::InvalidArgument bad image passed to a writer (size, channel or attribute names, deep
//                           offsets, non-finite deep Z), or an attribute name the format reserves
//   Status::Io              file cannot be created, or is missing, truncated or corrupt (the message
//                           has the path and OpenEXR's own message)
//   Status::Unsupported     a valid EXR this reader does not handle: subsampled channels, a deep
//                           file given to read_exr, a flat one to read_deep_exr, a deep file without
//                           Z or A, more than 2^32 - 1 deep samples
//   Status::OutOfMemory     the file's pixels do not fit in memory
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

namespace hs::io {

// Largest width or height accepted by the writers and readers.
inline constexpr int kMaxImageDimension = 65536;

struct ImageChannel {
  std::string name;
  std::vector<float> pixels;  // width * height, row-major, row 0 = top
};

struct ExrAttribute {
  std::string name;
  std::variant<std::string, double, int> value;
};

struct FlatImage {
  int width = 0, height = 0;
  std::vector<ImageChannel> channels;
  std::vector<ExrAttribute> attributes;
};

// Writes a ZIP-compressed scanline EXR. Each channel is FLOAT (32-bit) unless its name is listed
// in `half_channels` (every listed name must be a channel). Pixel values are written as they are,
// NaN and Inf included. Attributes: string -> StringAttribute, double -> DoubleAttribute,
// int -> IntAttribute. Names the format itself writes (channels, compression, dataWindow,
// displayWindow, lineOrder, pixelAspectRatio, screenWindowCenter, screenWindowWidth, type,
// version, chunkCount) are refused as attribute names.
// Note: an EXR channel list is sorted by name in the file, whatever order `channels` has.
void write_exr(const std::string& path, const FlatImage& image,
               const std::vector<std::string>& half_channels = {});

// Reads a flat EXR (scanline or tiled, first part): every channel converted to float, in the
// file's order (sorted by name); width and height are the data window's. Attributes: every string,
// double, int and float attribute (float reads back as double) except the reserved names above,
// sorted by name.
// A reader refuses (Status::OutOfMemory, before allocating) a file whose decoded buffers would
// exceed `max_bytes`: EXR compresses constant areas ~1000:1, so a small file may decode to
// gigabytes. The default is the context's default memory_limit_mb.
inline constexpr size_t kDefaultExrReadLimit = size_t(4096) << 20;
FlatImage read_exr(const std::string& path, size_t max_bytes = kDefaultExrReadLimit);

// Deep scanline image in the layout compositing tools read (OpenEXR "Interpreting Deep Pixels"):
// each sample has Z, ZBack and A (its alpha); no colour. Samples of a pixel are sorted by Z.
struct DeepImage {
  int width = 0, height = 0;
  std::vector<uint32_t> sample_offsets;  // width * height + 1, CSR into the arrays below, row 0 = top
  std::vector<float> z, z_back, alpha;   // one entry per sample
  std::vector<ExrAttribute> attributes;
};

// Writes a deep scanline EXR with FLOAT channels Z, ZBack and A, ZIPS-compressed (OpenEXR refuses
// ZIP for deep data). Requires, for each sample: finite Z, ZBack >= Z (not NaN, may be +Inf),
// alpha in [0, 1]; within a pixel, non-decreasing Z. Attributes as in write_exr.
void write_deep_exr(const std::string& path, const DeepImage& image);

// Reads a deep scanline EXR through DeepScanLineInputFile: Z and A are required, ZBack defaults
// to Z (point samples) when the file has none. Values are returned as stored, unchecked.
DeepImage read_deep_exr(const std::string& path, size_t max_bytes = kDefaultExrReadLimit);

}  // namespace hs::io
