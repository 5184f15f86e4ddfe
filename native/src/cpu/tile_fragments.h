// One tile's fragments, rasterized once and kept for every pass of a build (the passes then run as
// sweeps over this buffer instead of re-rasterizing the tile's segments each time).
//
// The order is SegmentRaster::rasterize_tile's: segments in index order, texels in row order
// within a segment. For any one texel its fragments therefore come in the same order as in a
// re-rasterizing pass, so every per-texel sum (and every map) is bit-identical to one.
//
// Structure of arrays, 10 bytes per fragment for the light views (texel, depth, b), plus 12 for the
// camera view's resolve (a, t, segment). The storage belongs to one thread and is reused from
// tile to tile and build to build, so the hot path touches no fresh pages.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "cpu/segment_raster.h"

namespace hs::cpu {

struct TileFragments {
  // texel: the texel within the tile, (y - ty0) * 16 + (x - tx0), with kCoreBit set for fragments
  // inside the strand's core (Fragment::core: what a plain depth map rasterizes).
  static constexpr uint16_t kTexelMask = 0xff;
  static constexpr uint16_t kCoreBit = 0x100;

  size_t count = 0;
  uint16_t* texel = nullptr;
  float* depth = nullptr;
  float* b = nullptr;
  // With `wide` storage only (the camera view): opacity, position along the segment, segment.
  float* a = nullptr;
  float* t = nullptr;
  uint32_t* segment = nullptr;

  size_t capacity() const { return capacity_; }
  bool wide() const { return wide_; }
  // Bytes per fragment of the two forms.
  static constexpr size_t kNarrowBytes = 2 + 4 + 4;
  static constexpr size_t kWideBytes = kNarrowBytes + 4 + 4 + 4;
  // Makes room for `capacity` fragments (keeps the storage when it is already large enough).
  void reserve(size_t capacity, bool wide);
  size_t memory_bytes() const { return capacity_ * (wide_ ? kWideBytes : kNarrowBytes); }

 private:
  size_t capacity_ = 0;
  bool wide_ = false;
  std::unique_ptr<unsigned char[]> storage_;
};

// Rasterizes `tile` of `raster` into `out` (out.count from 0). Returns false, with out.count
// meaningless, when the tile has more fragments than out.capacity(): the caller then falls back to
// re-rasterizing the tile for each pass, which gives the same results. Runs the fastest
// implementation this CPU supports; every implementation gives the same fragments, to the bit.
bool rasterize_tile_into(const SegmentRaster& raster, uint32_t tile, TileFragments& out);

// The portable scalar form, which every other implementation must reproduce exactly (the tests
// compare them).
bool rasterize_tile_into_scalar(const SegmentRaster& raster, uint32_t tile, TileFragments& out);
// The fragments of the texels [bx0, bx1) x [by0, by1) of `tile` only (a band of a tile too dense
// for the buffer), in the same order; texels are still numbered within the tile.
bool rasterize_band_into_scalar(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                                TileFragments& out);
// The same, by the fastest implementation this CPU supports (as rasterize_tile_into).
bool rasterize_band_into(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                         TileFragments& out);

}  // namespace hs::cpu
