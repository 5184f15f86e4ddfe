// Hair strands in world space: points plus per-strand offsets (variable length).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace hs {

// One hair object. Strand s owns points [offsets[s], offsets[s+1]); its segments join
// consecutive points. Per-strand opacity and colour are expanded to per point on ingest,
// so the passes only ever read per-point arrays.
struct Strands {
  std::vector<glm::vec3> points;        // world space
  std::vector<uint32_t> offsets{0};     // strand_count() + 1 entries, offsets[0] == 0
  std::vector<float> radius;            // per point, world units (half the strand width)
  std::vector<float> opacity;           // per point, in [0, 1]
  std::vector<glm::vec3> color;         // per point, linear RGB; empty when the source has none

  size_t strand_count() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  size_t point_count() const { return points.size(); }
  size_t segment_count() const;         // sum over strands of max(0, points - 1)
  bool has_nonzero_segment() const;     // some segment has length: the strands can cast a shadow
};

// Checks the invariants above and that every coordinate, radius and opacity is finite and in
// range. Throws hs::Error(InvalidArgument) naming the first offending strand and point, so a
// NaN from a simulation is reported, not rasterized. `what` prefixes the message
// (e.g. the file name).
void validate(const Strands& strands, const std::string& what);

// The segments of a set of strands as first-point indices into their concatenated point arrays
// (segment i joins points p and p + 1): the topology both backends rasterize.
std::vector<uint32_t> segment_first_points(const std::vector<const Strands*>& hair);

}  // namespace hs
