// Loaders for the two common research hair formats: AMD TressFX (.tfx, 4.x) and Cem Yuksel's
// cyHair (.hair). Both are little-endian binary files; every count and offset in a header is
// checked against the file size before anything is allocated or read, so a corrupt or hostile
// file ends in an hs::Error, never a crash or a huge allocation.
//
// Errors (all hs::Error):
//   Status::Io              file missing or unreadable (message has the path and strerror), or
//                           content truncated or corrupt (message names the field, the offset
//                           and the file size)
//   Status::OutOfMemory     the file holds more than HairLoadOptions::max_points points
//   Status::InvalidArgument non-finite coordinate, radius, opacity or colour (from hs::validate),
//                           or an unknown extension in load_hair_file
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/strands.h"

namespace hs::io {

// The file's up axis. Output is always Z-up (Blender's convention).
enum class UpAxis { Y, Z };

struct HairLoadOptions {
  UpAxis up = UpAxis::Y;              // Y-up files are rotated to Z-up: (x, y, z) -> (x, -z, y)
  float default_radius = 5e-5f;       // file units, where the file has no thickness (transforms scale it)
  float default_opacity = 1.0f;       // used when the file carries no transparency
  uint64_t max_points = 64ull << 20;  // larger files are refused with Status::OutOfMemory
};

// TressFX 4.x: positions (required), per-strand thickness (radius = default_radius * thickness)
// and per-vertex colour (rgb) are read; UVs are checked for bounds but not loaded.
Strands load_tfx(const std::string& path, const HairLoadOptions& options = {});

// cyHair: segments, points (required), thickness (radius = thickness / 2), transparency
// (opacity = 1 - transparency, clamped to [0, 1]) and colour, each per point or from the header
// defaults.
Strands load_cyhair(const std::string& path, const HairLoadOptions& options = {});

// Dispatches on the extension, case-insensitively: .tfx -> load_tfx, .hair -> load_cyhair.
// Any other extension -> Status::InvalidArgument.
Strands load_hair_file(const std::string& path, const HairLoadOptions& options = {});

// The same from memory, so tests and fuzzers need no files. `name` prefixes every message.
Strands parse_tfx(const uint8_t* data, size_t size, const std::string& name,
                  const HairLoadOptions& options = {});
Strands parse_cyhair(const uint8_t* data, size_t size, const std::string& name,
                     const HairLoadOptions& options = {});

}  // namespace hs::io
