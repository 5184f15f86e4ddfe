#include "io/hair_files.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <new>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "io/input_file.h"

namespace hs::io {
namespace {

constexpr uint64_t kTfxHeaderBytes = 160;
constexpr uint64_t kCyHairHeaderBytes = 128;

// cyHair flag bits; the arrays follow the header in this order, each only where its bit is set.
constexpr uint32_t kHasSegments = 1u << 0;
constexpr uint32_t kHasPoints = 1u << 1;
constexpr uint32_t kHasThickness = 1u << 2;
constexpr uint32_t kHasTransparency = 1u << 3;
constexpr uint32_t kHasColor = 1u << 4;

// Fields are assembled byte by byte, so neither the host's byte order nor the alignment of `p`
// matters; floats are bit-copied with memcpy.
uint32_t read_u32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

uint16_t read_u16(const uint8_t* p) { return uint16_t(p[0] | p[1] << 8); }

float read_f32(const uint8_t* p) {
  const uint32_t bits = read_u32(p);
  float value;
  std::memcpy(&value, &bits, sizeof value);
  return value;
}

glm::vec3 read_vec3(const uint8_t* p) { return {read_f32(p), read_f32(p + 4), read_f32(p + 8)}; }

// Output is Z-up: a Y-up file is turned +90 degrees about X, which keeps it right-handed.
glm::vec3 to_z_up(const glm::vec3& p, UpAxis up) { return up == UpAxis::Y ? glm::vec3(p.x, -p.z, p.y) : p; }

bool is_finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

std::string format_float(float value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", double(value));
  return text;
}

[[noreturn]] void corrupt(const std::string& name, const std::string& what, uint64_t file_size) {
  fail(Status::Io, name + ": " + what + " (file is " + std::to_string(file_size) + " bytes)");
}

// Throws unless `count` items of `stride` bytes from `offset` lie inside the file. It divides
// instead of multiplying, so no count a header can hold overflows the check.
void check_array(const std::string& name, uint64_t file_size, const std::string& what, uint64_t offset,
                 uint64_t count, uint64_t stride) {
  if (offset > file_size || count > (file_size - offset) / stride)
    corrupt(name,
            what + ": " + std::to_string(count) + " x " + std::to_string(stride) + " bytes at offset " +
                std::to_string(offset) + " run past the end of the file",
            file_size);
}

// Called only after the counts were checked against the file size, so a corrupt header reads as
// Io and only a genuinely large file as OutOfMemory.
void check_point_limit(const std::string& name, uint64_t point_count, const HairLoadOptions& options) {
  if (point_count > options.max_points)
    fail(Status::OutOfMemory, name + ": " + std::to_string(point_count) + " points exceed the limit of " +
                                  std::to_string(options.max_points) + " (HairLoadOptions::max_points)");
  if (point_count > std::numeric_limits<uint32_t>::max())
    fail(Status::OutOfMemory,
         name + ": " + std::to_string(point_count) + " points do not fit the 32-bit strand offsets");
}

void check_options(const HairLoadOptions& options, const std::string& name) {
  if (!(std::isfinite(options.default_radius) && options.default_radius >= 0.0f))
    fail(Status::InvalidArgument, name + ": HairLoadOptions::default_radius must be finite and >= 0, not " +
                                      format_float(options.default_radius));
  if (!(options.default_opacity >= 0.0f && options.default_opacity <= 1.0f))
    fail(Status::InvalidArgument, name + ": HairLoadOptions::default_opacity must be in [0, 1], not " +
                                      format_float(options.default_opacity));
}

// hs::validate covers points, radius and opacity; colour is checked here so a NaN colour is
// reported as well instead of reaching a render.
Strands finish(Strands&& strands, const std::string& name) {
  validate(strands, name);
  for (size_t i = 0; i < strands.color.size(); ++i)
    if (!is_finite(strands.color[i]))
      fail(Status::InvalidArgument, name + ": point " + std::to_string(i) + " has a non-finite colour");
  return std::move(strands);
}

// --------------------------------------------------------------------------------------------
// TressFX

struct TfxLayout {
  uint32_t strand_count = 0;
  uint32_t vertices_per_strand = 0;
  uint64_t vertex_count = 0;
  uint32_t positions_at = 0;  // byte offsets from the start of the file; 0 = absent
  uint32_t thickness_at = 0;
  uint32_t colors_at = 0;
};

// Vets the header against the file size. `header` must hold kTfxHeaderBytes whenever
// file_size does; it is not read otherwise.
TfxLayout check_tfx_header(const uint8_t* header, uint64_t file_size, const std::string& name,
                           const HairLoadOptions& options) {
  if (file_size < kTfxHeaderBytes) corrupt(name, "shorter than the 160-byte TressFX header", file_size);
  const float version = read_f32(header);
  if (!(version >= 4.0f && version < 5.0f))
    corrupt(name, "unsupported TressFX version " + format_float(version) + " (expected 4.x)", file_size);

  TfxLayout layout;
  layout.strand_count = read_u32(header + 4);
  layout.vertices_per_strand = read_u32(header + 8);
  layout.positions_at = read_u32(header + 12);
  const uint32_t strand_uvs_at = read_u32(header + 16);
  const uint32_t vertex_uvs_at = read_u32(header + 20);
  layout.thickness_at = read_u32(header + 24);
  layout.colors_at = read_u32(header + 28);
  if (layout.vertices_per_strand == 0) corrupt(name, "numVerticesPerStrand is 0", file_size);
  if (layout.positions_at == 0)
    corrupt(name, "offsetVertexPosition is 0: the file has no vertex positions", file_size);
  layout.vertex_count = uint64_t(layout.strand_count) * layout.vertices_per_strand;  // < 2^64

  // UVs are not loaded, but an offset past the end still means a corrupt file.
  struct Array {
    const char* what;
    uint32_t offset;
    uint64_t count;
    uint64_t stride;
  };
  const Array arrays[] = {
      {"vertex positions (offsetVertexPosition)", layout.positions_at, layout.vertex_count, 16},
      {"strand UVs (offsetStrandUV)", strand_uvs_at, layout.strand_count, 8},
      {"vertex UVs (offsetVertexUV)", vertex_uvs_at, layout.vertex_count, 8},
      {"strand thickness (offsetStrandThickness)", layout.thickness_at, layout.strand_count, 4},
      {"vertex colours (offsetVertexColor)", layout.colors_at, layout.vertex_count, 16},
  };
  for (const Array& array : arrays) {
    if (array.offset == 0) continue;
    if (array.offset < kTfxHeaderBytes)
      corrupt(name,
              std::string(array.what) + " at offset " + std::to_string(array.offset) +
                  " lies inside the 160-byte header",
              file_size);
    check_array(name, file_size, array.what, array.offset, array.count, array.stride);
  }
  check_point_limit(name, layout.vertex_count, options);
  return layout;
}

Strands parse_tfx_unguarded(const uint8_t* data, size_t size, const std::string& name,
                            const HairLoadOptions& options) {
  const TfxLayout layout = check_tfx_header(data, size, name, options);
  const size_t strand_count = layout.strand_count;
  const size_t per_strand = layout.vertices_per_strand;
  const size_t vertex_count = size_t(layout.vertex_count);  // <= 2^32 - 1 after check_point_limit

  Strands strands;
  strands.offsets.resize(strand_count + 1);
  for (size_t s = 0; s <= strand_count; ++s) strands.offsets[s] = uint32_t(s * per_strand);

  strands.points.resize(vertex_count);
  const uint8_t* positions = data + layout.positions_at;
  for (size_t i = 0; i < vertex_count; ++i)
    strands.points[i] = to_z_up(read_vec3(positions + 16 * i), options.up);

  strands.radius.assign(vertex_count, options.default_radius);
  if (layout.thickness_at != 0) {
    const uint8_t* thickness = data + layout.thickness_at;
    for (size_t s = 0; s < strand_count; ++s) {
      const float radius = options.default_radius * read_f32(thickness + 4 * s);
      std::fill_n(strands.radius.begin() + std::ptrdiff_t(s * per_strand), per_strand, radius);
    }
  }
  strands.opacity.assign(vertex_count, options.default_opacity);  // TressFX carries no transparency
  if (layout.colors_at != 0) {
    strands.color.resize(vertex_count);
    const uint8_t* colors = data + layout.colors_at;
    for (size_t i = 0; i < vertex_count; ++i) strands.color[i] = read_vec3(colors + 16 * i);  // drop alpha
  }
  return finish(std::move(strands), name);
}

// --------------------------------------------------------------------------------------------
// cyHair

struct CyHairLayout {
  uint32_t strand_count = 0;
  uint32_t point_count = 0;
  uint32_t flags = 0;
  uint32_t default_segments = 0;
  float default_thickness = 0.0f;
  float default_transparency = 0.0f;
  glm::vec3 default_color{0.0f};
  uint64_t segments_at = 0;  // byte offsets from the start of the file; 0 = absent
  uint64_t points_at = 0;
  uint64_t thickness_at = 0;
  uint64_t transparency_at = 0;
  uint64_t colors_at = 0;
};

// Vets the header against the file size. `header` must hold kCyHairHeaderBytes whenever
// file_size does; it is not read otherwise. The segment sum needs the segments array, so
// parse_cyhair checks it.
CyHairLayout check_cyhair_header(const uint8_t* header, uint64_t file_size, const std::string& name,
                                 const HairLoadOptions& options) {
  if (file_size < kCyHairHeaderBytes) corrupt(name, "shorter than the 128-byte cyHair header", file_size);
  if (std::memcmp(header, "HAIR", 4) != 0) corrupt(name, "bad signature (expected \"HAIR\")", file_size);

  CyHairLayout layout;
  layout.strand_count = read_u32(header + 4);
  layout.point_count = read_u32(header + 8);
  layout.flags = read_u32(header + 12);
  layout.default_segments = read_u32(header + 16);
  layout.default_thickness = read_f32(header + 20);
  layout.default_transparency = read_f32(header + 24);
  layout.default_color = read_vec3(header + 28);
  if (!(layout.flags & kHasPoints)) corrupt(name, "no points array (flag bit 1 is clear)", file_size);

  // The arrays lie back to back after the header.
  uint64_t cursor = kCyHairHeaderBytes;
  const auto place = [&](uint32_t bit, const char* what, uint64_t count, uint64_t stride) -> uint64_t {
    if (!(layout.flags & bit)) return 0;
    check_array(name, file_size, what, cursor, count, stride);
    const uint64_t at = cursor;
    cursor += count * stride;  // cannot overflow: it was just checked to end inside the file
    return at;
  };
  layout.segments_at = place(kHasSegments, "segments array", layout.strand_count, 2);
  layout.points_at = place(kHasPoints, "points array", layout.point_count, 12);
  layout.thickness_at = place(kHasThickness, "thickness array", layout.point_count, 4);
  layout.transparency_at = place(kHasTransparency, "transparency array", layout.point_count, 4);
  layout.colors_at = place(kHasColor, "colour array", layout.point_count, 12);

  if (!(layout.flags & kHasSegments)) {
    // (2^32 - 1) * 2^32 < 2^64, so the product cannot overflow.
    const uint64_t implied = uint64_t(layout.strand_count) * (uint64_t(layout.default_segments) + 1);
    if (implied != layout.point_count)
      corrupt(name,
              "numStrands (" + std::to_string(layout.strand_count) + ") x (defaultSegments (" +
                  std::to_string(layout.default_segments) + ") + 1) = " + std::to_string(implied) +
                  " points, but numPoints is " + std::to_string(layout.point_count),
              file_size);
  }
  check_point_limit(name, layout.point_count, options);
  return layout;
}

Strands parse_cyhair_unguarded(const uint8_t* data, size_t size, const std::string& name,
                               const HairLoadOptions& options) {
  const CyHairLayout layout = check_cyhair_header(data, size, name, options);
  const size_t strand_count = layout.strand_count;
  const size_t point_count = layout.point_count;

  Strands strands;
  if (layout.segments_at != 0) {
    // Sum first, so a bad segments array is refused before the offsets are allocated.
    const uint8_t* segments = data + layout.segments_at;
    uint64_t total = 0;  // at most 2^32 * 2^16
    for (size_t s = 0; s < strand_count; ++s) total += uint64_t(read_u16(segments + 2 * s)) + 1;
    if (total != point_count)
      corrupt(name,
              "the segments array adds up to " + std::to_string(total) + " points, but numPoints is " +
                  std::to_string(point_count),
              size);
    strands.offsets.resize(strand_count + 1);
    strands.offsets[0] = 0;
    for (size_t s = 0; s < strand_count; ++s)
      strands.offsets[s + 1] = strands.offsets[s] + read_u16(segments + 2 * s) + 1;
  } else {
    // check_cyhair_header made sure strand_count * per_strand == point_count.
    const size_t per_strand = size_t(layout.default_segments) + 1;
    strands.offsets.resize(strand_count + 1);
    for (size_t s = 0; s <= strand_count; ++s) strands.offsets[s] = uint32_t(s * per_strand);
  }

  strands.points.resize(point_count);
  const uint8_t* points = data + layout.points_at;
  for (size_t i = 0; i < point_count; ++i)
    strands.points[i] = to_z_up(read_vec3(points + 12 * i), options.up);

  // cyHair thickness is a width, so the radius is half of it.
  if (layout.thickness_at != 0) {
    strands.radius.resize(point_count);
    const uint8_t* thickness = data + layout.thickness_at;
    for (size_t i = 0; i < point_count; ++i) strands.radius[i] = 0.5f * read_f32(thickness + 4 * i);
  } else {
    const float radius = 0.5f * layout.default_thickness;
    strands.radius.assign(point_count,
                          std::isfinite(radius) && radius > 0.0f ? radius : options.default_radius);
  }

  if (layout.transparency_at != 0) {
    strands.opacity.resize(point_count);
    const uint8_t* transparency = data + layout.transparency_at;
    for (size_t i = 0; i < point_count; ++i) {
      const float value = read_f32(transparency + 4 * i);
      if (!std::isfinite(value))
        fail(Status::InvalidArgument,
             name + ": point " + std::to_string(i) + " has a non-finite transparency");
      strands.opacity[i] = std::clamp(1.0f - value, 0.0f, 1.0f);
    }
  } else {
    // A header default that is not a number carries no transparency at all.
    const float value = layout.default_transparency;
    strands.opacity.assign(
        point_count, std::isfinite(value) ? std::clamp(1.0f - value, 0.0f, 1.0f) : options.default_opacity);
  }

  if (layout.colors_at != 0) {
    strands.color.resize(point_count);
    const uint8_t* colors = data + layout.colors_at;
    for (size_t i = 0; i < point_count; ++i) strands.color[i] = read_vec3(colors + 12 * i);
  } else if (is_finite(layout.default_color)) {
    strands.color.assign(point_count, layout.default_color);
  }  // else: an unusable default colour leaves the hair without colour
  return finish(std::move(strands), name);
}

// --------------------------------------------------------------------------------------------
// Files

void read_exact(std::FILE* file, uint8_t* out, size_t count, const std::string& path) {
  if (count == 0) return;
  errno = 0;
  if (std::fread(out, 1, count, file) == count) return;
  if (std::ferror(file)) fail(Status::Io, "cannot read '" + path + "': " + std::strerror(errno));
  fail(Status::Io, "cannot read '" + path + "': it ended early (did it change while being read?)");
}

// Reads the header, lets `check_header(header, file_size)` vet it against the real file size,
// and only then reads the rest, so a corrupt or oversized file is refused before a large buffer
// is allocated.
template <class CheckHeader>
std::vector<uint8_t> read_hair_file(const std::string& path, uint64_t header_bytes,
                                    const CheckHeader& check_header) {
  const InputFile file = open_input_file(path);
  const uint64_t file_size = input_file_size(path);

  std::vector<uint8_t> bytes(size_t(std::min(file_size, header_bytes)));
  read_exact(file.get(), bytes.data(), bytes.size(), path);
  check_header(bytes.data(), file_size);  // throws when file_size < header_bytes
  bytes.resize(size_t(file_size));
  read_exact(file.get(), bytes.data() + header_bytes, size_t(file_size - header_bytes), path);
  return bytes;
}

}  // namespace

Strands parse_tfx(const uint8_t* data, size_t size, const std::string& name, const HairLoadOptions& options) {
  check_options(options, name);
  if (data == nullptr && size != 0) fail(Status::InvalidArgument, name + ": null data with a nonzero size");
  return guard_allocation(name + ": out of memory while loading hair",
                          [&] { return parse_tfx_unguarded(data, size, name, options); });
}

Strands parse_cyhair(const uint8_t* data, size_t size, const std::string& name,
                     const HairLoadOptions& options) {
  check_options(options, name);
  if (data == nullptr && size != 0) fail(Status::InvalidArgument, name + ": null data with a nonzero size");
  return guard_allocation(name + ": out of memory while loading hair",
                          [&] { return parse_cyhair_unguarded(data, size, name, options); });
}

Strands load_tfx(const std::string& path, const HairLoadOptions& options) {
  check_options(options, path);
  return guard_allocation(path + ": out of memory while loading hair", [&] {
    const std::vector<uint8_t> bytes = read_hair_file(
        path, kTfxHeaderBytes,
        [&](const uint8_t* header, uint64_t size) { check_tfx_header(header, size, path, options); });
    return parse_tfx_unguarded(bytes.data(), bytes.size(), path, options);
  });
}

Strands load_cyhair(const std::string& path, const HairLoadOptions& options) {
  check_options(options, path);
  return guard_allocation(path + ": out of memory while loading hair", [&] {
    const std::vector<uint8_t> bytes = read_hair_file(
        path, kCyHairHeaderBytes,
        [&](const uint8_t* header, uint64_t size) { check_cyhair_header(header, size, path, options); });
    return parse_cyhair_unguarded(bytes.data(), bytes.size(), path, options);
  });
}

Strands load_hair_file(const std::string& path, const HairLoadOptions& options) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".tfx") return load_tfx(path, options);
  if (extension == ".hair") return load_cyhair(path, options);
  fail(Status::InvalidArgument,
       "'" + path + "': unknown hair file extension '" + extension + "' (expected .tfx or .hair)");
}

}  // namespace hs::io
