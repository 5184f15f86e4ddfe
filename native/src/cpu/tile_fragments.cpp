#include "cpu/tile_fragments.h"

#include <algorithm>

#include "cpu/tile_raster_simd.h"

namespace hs::cpu {

void TileFragments::reserve(size_t capacity, bool wide) {
  if (capacity <= capacity_ && wide == wide_ && storage_) return;
  // One block, arrays 64-byte aligned: the 4-byte arrays first, the 2-byte texels last.
  const auto round = [](size_t bytes) { return (bytes + 63) & ~size_t(63); };
  const size_t f4 = round(capacity * 4), u2 = round(capacity * 2);
  const size_t bytes = 64 + f4 * (wide ? 5 : 2) + u2;
  storage_.reset(new unsigned char[bytes]);
  unsigned char* p = storage_.get();
  p += (64 - reinterpret_cast<uintptr_t>(p) % 64) % 64;
  depth = reinterpret_cast<float*>(p), p += f4;
  b = reinterpret_cast<float*>(p), p += f4;
  if (wide) {
    a = reinterpret_cast<float*>(p), p += f4;
    t = reinterpret_cast<float*>(p), p += f4;
    segment = reinterpret_cast<uint32_t*>(p), p += f4;
  } else {
    a = t = nullptr;
    segment = nullptr;
  }
  texel = reinterpret_cast<uint16_t*>(p);
  capacity_ = capacity;
  wide_ = wide;
  count = 0;
}

bool rasterize_band_into_scalar(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                                TileFragments& out) {
  const int tx0 = int(tile % uint32_t(raster.tiles_x())) * kTileSize;
  const int ty0 = int(tile / uint32_t(raster.tiles_x())) * kTileSize;
  const size_t capacity = out.capacity();
  const bool wide = out.wide();
  const size_t band_texels = size_t(bx1 - bx0) * size_t(by1 - by0);
  const std::vector<uint32_t>& offsets = raster.tile_offsets();
  const LargeVector<uint32_t>& segments = raster.tile_segments();
  size_t n = 0;
  for (uint32_t i = offsets[tile]; i < offsets[tile + 1]; ++i) {
    const uint32_t seg = segments[i];
    // A segment leaves at most one fragment per texel: check room once per segment.
    if (n + band_texels > capacity) {
      size_t m = 0;
      raster.for_each_segment_fragment(seg, bx0, by0, bx1, by1, [&](int, int, const raster::FragmentSample&, float) { ++m; });
      if (n + m > capacity) {
        out.count = n;
        return false;
      }
    }
    raster.for_each_segment_fragment(seg, bx0, by0, bx1, by1, [&](int x, int y, const raster::FragmentSample& hit, float b) {
      out.texel[n] = uint16_t((y - ty0) * kTileSize + (x - tx0)) | (hit.core ? TileFragments::kCoreBit : 0);
      out.depth[n] = hit.depth;
      out.b[n] = b;
      if (wide) out.a[n] = hit.a, out.t[n] = hit.t, out.segment[n] = seg;
      ++n;
    });
  }
  out.count = n;
  return true;
}

bool rasterize_tile_into_scalar(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  const int tx0 = int(tile % uint32_t(raster.tiles_x())) * kTileSize;
  const int ty0 = int(tile / uint32_t(raster.tiles_x())) * kTileSize;
  return rasterize_band_into_scalar(raster, tile, tx0, ty0, std::min(tx0 + kTileSize, raster.width()),
                                    std::min(ty0 + kTileSize, raster.height()), out);
}

bool rasterize_tile_into(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  return scalar_raster() ? rasterize_tile_into_scalar(raster, tile, out) : rasterize_tile_into_simd(raster, tile, out);
}

bool rasterize_band_into(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                         TileFragments& out) {
  return scalar_raster() ? rasterize_band_into_scalar(raster, tile, bx0, by0, bx1, by1, out)
                         : rasterize_band_into_simd(raster, tile, bx0, by0, bx1, by1, out);
}

}  // namespace hs::cpu
