// The light view's segments, projected and binned into 16x16-texel tiles on the host: the input
// of every GPU pass. It is hs::cpu::SegmentRaster's own setup (projection, tile binning, per-tile
// sort), copied out, so the GPU rasterizes exactly the CPU's points in exactly the CPU's order.
#pragma once

#include <cstdint>
#include <vector>

#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/segment_raster.h"

namespace hs::vk {

struct LightTiles {
  int width = 0, height = 0;
  int tiles_x = 0, tiles_y = 0;
  std::vector<cpu::ProjectedPoint> points;
  std::vector<uint32_t> segment_first_point;  // segment i joins points p and p + 1
  std::vector<uint32_t> tile_offsets;         // tile_count() + 1
  std::vector<uint32_t> tile_segments;        // segment indices per tile, ascending

  uint32_t tile_count() const { return uint32_t(tiles_x) * uint32_t(tiles_y); }
  uint64_t memory_bytes() const;  // what SegmentRaster::memory_bytes() counts
};

// Throws hs::Error like SegmentRaster: InvalidArgument for no segments or a bad kernel width,
// OutOfMemory when the tile lists exceed `memory_limit_bytes`.
LightTiles bin_light_tiles(const std::vector<const Strands*>& hair, const LightView& view,
                           const Settings& settings, uint64_t memory_limit_bytes);

}  // namespace hs::vk
