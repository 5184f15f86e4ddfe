// The segment rasterizer of the light view (paper §3.4), shared by every shadow method. Its kernel
// (a segment's ribbon, each row's span of texels and each texel's fragment) is
// shaders/segment_raster_shared.h, the text the device runs too.
//
// Data is flat and tiled so that it maps one to one onto a compute shader: points are projected
// once, segments are binned into 16x16-texel tiles, and a pass walks each tile's segments in
// index order. One tile is processed by one task, so per-texel sums are accumulated in a fixed
// order and results do not depend on the thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/large_blocks.h"
#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "raster_shared.h"
#include "segment_raster_shared.h"
#include "shadow/texel_math.h"

namespace hs::cpu {

// A point of a strand in light-view terms: the layout the device reads too (raster_shared.h).
using ProjectedPoint = gpu::GpuPoint;

// One fragment: a (segment, texel) pair.
struct Fragment {
  uint32_t texel;   // y * width + x
  float depth;      // normalised depth of the nearest point of the segment
  float b;          // optical weight -ln(1 - a)
  float a;          // opacity (coverage times strand opacity)
  uint32_t segment; // index into the raster's segments
  float t;          // position of the nearest point along the segment, [0, 1]
  bool core;        // inside the strand's own 1-texel-wide core: what a plain depth map rasterizes
};

constexpr int kTileSize = HS_TILE_SIZE;

class SegmentRaster {
 public:
  // Projects and bins every segment of `hair`. Throws hs::Error for no segments, or when the
  // tile lists would exceed `memory_limit_bytes`.
  SegmentRaster(const std::vector<const Strands*>& hair, const LightView& view, const Settings& settings,
                uint64_t memory_limit_bytes);
  // General form (the camera view uses it): points already projected into a width x height
  // raster, segments as first-point indices. `opaque_depth` (width*height, or empty) drops
  // fragments behind an opaque surface, so meshes hide hair in every method.
  SegmentRaster(const std::vector<ProjectedPoint>& points, std::vector<uint32_t> segment_first_point, int width,
                int height, float kernel_width, uint64_t memory_limit_bytes);
  SegmentRaster(LargeVector<ProjectedPoint> points, std::vector<uint32_t> segment_first_point, int width,
                int height, float kernel_width, uint64_t memory_limit_bytes);
  void set_opaque_depth(const std::vector<float>* opaque_depth) { opaque_depth_ = opaque_depth ? opaque_depth->data() : nullptr; }
  void set_opaque_depth(const float* opaque_depth) { opaque_depth_ = opaque_depth; }  // width*height, or null
  void set_opaque_depth(std::nullptr_t) { opaque_depth_ = nullptr; }

  int resolution() const { return width_; }  // square light views
  int width() const { return width_; }
  int height() const { return height_; }
  int tiles_x() const { return tiles_x_; }
  uint32_t tile_count() const { return uint32_t(tiles_x_) * uint32_t(tiles_y_); }
  const ProjectedPoint& point(uint32_t i) const { return points_[i]; }
  // The flat arrays themselves, for the Vulkan backend's upload (it rasterizes the same lists).
  const LargeVector<ProjectedPoint>& points() const { return points_; }
  const std::vector<uint32_t>& segments() const { return segment_first_point_; }
  const std::vector<uint32_t>& tile_offsets() const { return tile_offsets_; }
  const LargeVector<uint32_t>& tile_segments() const { return tile_segments_; }
  int tiles_y() const { return tiles_y_; }
  uint32_t segment_first_point(uint32_t seg) const { return segment_first_point_[seg]; }
  size_t segment_count() const { return segment_first_point_.size(); }
  uint64_t tile_entries() const { return tile_segments_.size(); }
  uint64_t memory_bytes() const;
  // What rasterize_segment reads besides the flat arrays, for the SIMD rasterizer
  // (cpu/tile_raster_simd.cpp), which reproduces it to the bit.
  float sigma() const { return sigma_; }
  float support() const { return support_; }
  const float* cdf_table() const { return cdf_; }
  const float* opaque_depth() const { return opaque_depth_; }

  // Calls visit(const Fragment&) for every fragment of `tile`, segments in index order, texels
  // in row order within each segment.
  template <class Visit>
  void rasterize_tile(uint32_t tile, Visit&& visit) const;
  // The fragments of segment `seg` in the texels [tx0, tx1) x [ty0, ty1), rows in order: calls
  // visit(x, y, const raster::FragmentSample&, float b) with b its optical weight.
  template <class Visit>
  void for_each_segment_fragment(uint32_t seg, int tx0, int ty0, int tx1, int ty1, Visit&& visit) const;

 private:
  template <class Visit>
  void rasterize_segment(uint32_t seg, int tx0, int ty0, int tx1, int ty1, Visit& visit) const;

  void bin_segments(uint64_t memory_limit_bytes);

  int width_, height_;
  int tiles_x_, tiles_y_;
  const float* opaque_depth_ = nullptr;
  float sigma_;
  float support_;                            // 3 sigma: the Gaussian tail beyond is dropped (0.27% of a
                                             // thin strand's coverage)
  const float* cdf_;                         // texel::gaussian_cdf_table()
  // From the large-block cache: a build's 24 B per point on fresh pages cost more than projecting.
  LargeVector<ProjectedPoint> points_;
  std::vector<uint32_t> segment_first_point_;  // segment i joins points p and p + 1
  std::vector<uint32_t> tile_offsets_;       // tile_count() + 1
  LargeVector<uint32_t> tile_segments_;      // segment indices per tile, ascending (a block a
                                             // build frees, the next one's: no fresh pages)
};

using raster::kMinFragmentOpacity;

template <class Visit>
void SegmentRaster::rasterize_tile(uint32_t tile, Visit&& visit) const {
  const int tx0 = int(tile % uint32_t(tiles_x_)) * kTileSize;
  const int ty0 = int(tile / uint32_t(tiles_x_)) * kTileSize;
  const int tx1 = std::min(tx0 + kTileSize, width_);
  const int ty1 = std::min(ty0 + kTileSize, height_);
  for (uint32_t i = tile_offsets_[tile]; i < tile_offsets_[tile + 1]; ++i)
    rasterize_segment(tile_segments_[i], tx0, ty0, tx1, ty1, visit);
}

template <class Visit>
void SegmentRaster::rasterize_segment(uint32_t seg, int tx0, int ty0, int tx1, int ty1, Visit& visit) const {
  for_each_segment_fragment(seg, tx0, ty0, tx1, ty1, [&](int x, int y, const raster::FragmentSample& hit, float b) {
    Fragment f;
    f.texel = uint32_t(y) * uint32_t(width_) + uint32_t(x);
    f.depth = hit.depth;
    f.a = hit.a;
    f.b = b;
    f.segment = seg;
    f.t = hit.t;
    f.core = hit.core;
    visit(f);
  });
}

template <class Visit>
void SegmentRaster::for_each_segment_fragment(uint32_t seg, int tx0, int ty0, int tx1, int ty1, Visit&& visit) const {
  const uint32_t first = segment_first_point_[seg];
  const raster::StagedSegment s =
      raster::stage_segment(points_[first], points_[first + 1], first, support_, tx0, ty0, tx1, ty1);
  const float inv_sigma = 1.0f / sigma_;
  const float* cdf_table = cdf_;
  const float* opaque = opaque_depth_;
  for (int y = s.y_lo; y < s.y_hi; ++y) {
    int x_lo, x_hi;
    if (!raster::row_span(s, y, support_, tx0, tx1, x_lo, x_hi)) continue;
    const float* opaque_row = opaque ? opaque + size_t(y) * size_t(width_) : nullptr;
    for (int x = x_lo; x < x_hi; ++x) {
      raster::FragmentSample hit;
      if (!raster::fragment_at(s, x, y, support_, inv_sigma, cdf_table, hit)) continue;
      if (opaque_row && hit.depth > opaque_row[x]) continue;  // hidden behind a mesh
      visit(x, y, hit, texel::optical_weight(hit.a));
    }
  }
}

}  // namespace hs::cpu
