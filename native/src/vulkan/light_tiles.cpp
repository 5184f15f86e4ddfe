#include "vulkan/light_tiles.h"

namespace hs::vk {

uint64_t LightTiles::memory_bytes() const {
  return points.size() * sizeof(cpu::ProjectedPoint) + segment_first_point.size() * sizeof(uint32_t) +
         tile_offsets.size() * sizeof(uint32_t) + tile_segments.size() * sizeof(uint32_t);
}

LightTiles bin_light_tiles(const std::vector<const Strands*>& hair, const LightView& view,
                           const Settings& settings, uint64_t memory_limit_bytes) {
  // The CPU's own setup, so both backends rasterize identical points in identical per-tile order.
  const cpu::SegmentRaster raster(hair, view, settings, memory_limit_bytes);
  LightTiles t;
  t.width = raster.width();
  t.height = raster.height();
  t.tiles_x = raster.tiles_x();
  t.tiles_y = raster.tiles_y();
  t.points = raster.points();
  t.segment_first_point = raster.segments();
  t.tile_offsets = raster.tile_offsets();
  t.tile_segments = raster.tile_segments();
  return t;
}

}  // namespace hs::vk
