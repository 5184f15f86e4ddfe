#include "cpu/tile_fragments.h"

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

bool rasterize_tile_into_scalar(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  const uint32_t width = uint32_t(raster.width());
  const uint32_t tx0 = (tile % uint32_t(raster.tiles_x())) * kTileSize;
  const uint32_t ty0 = (tile / uint32_t(raster.tiles_x())) * kTileSize;
  const size_t capacity = out.capacity();
  const bool wide = out.wide();
  size_t n = 0;
  bool fits = true;
  raster.rasterize_tile(tile, [&](const Fragment& f) {
    if (n == capacity) {
      fits = false;
      return;
    }
    const uint32_t x = f.texel % width - tx0, y = f.texel / width - ty0;
    out.texel[n] = uint16_t(y * kTileSize + x) | (f.core ? TileFragments::kCoreBit : 0);
    out.depth[n] = f.depth;
    out.b[n] = f.b;
    if (wide) out.a[n] = f.a, out.t[n] = f.t, out.segment[n] = f.segment;
    ++n;
  });
  out.count = n;
  return fits;
}

bool rasterize_tile_into(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  return scalar_raster() ? rasterize_tile_into_scalar(raster, tile, out) : rasterize_tile_into_simd(raster, tile, out);
}

}  // namespace hs::cpu
