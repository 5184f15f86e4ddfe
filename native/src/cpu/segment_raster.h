// The segment rasterizer of the light view (paper §3.4), shared by every shadow method: each
// segment is a screen-aligned ribbon whose opacity profile is the strand's width (a box)
// convolved with a Gaussian of sigma = kernel_width texels, across and along the segment. Along
// the segment the box is [0, L], so consecutive segments of a strand sum to one seamless ribbon.
//
// Data is flat and tiled so that it maps one to one onto a compute shader: points are projected
// once, segments are binned into 16x16-texel tiles, and a pass walks each tile's segments in
// index order. One tile is processed by one task, so per-texel sums are accumulated in a fixed
// order and results do not depend on the thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "raster_shared.h"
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
  SegmentRaster(std::vector<ProjectedPoint> points, std::vector<uint32_t> segment_first_point, int width,
                int height, float kernel_width, uint64_t memory_limit_bytes);
  void set_opaque_depth(const std::vector<float>* opaque_depth) { opaque_depth_ = opaque_depth; }

  int resolution() const { return width_; }  // square light views
  int width() const { return width_; }
  int height() const { return height_; }
  int tiles_x() const { return tiles_x_; }
  uint32_t tile_count() const { return uint32_t(tiles_x_) * uint32_t(tiles_y_); }
  const ProjectedPoint& point(uint32_t i) const { return points_[i]; }
  // The flat arrays themselves, for the Vulkan backend's upload (it rasterizes the same lists).
  const std::vector<ProjectedPoint>& points() const { return points_; }
  const std::vector<uint32_t>& segments() const { return segment_first_point_; }
  const std::vector<uint32_t>& tile_offsets() const { return tile_offsets_; }
  const std::vector<uint32_t>& tile_segments() const { return tile_segments_; }
  int tiles_y() const { return tiles_y_; }
  uint32_t segment_first_point(uint32_t seg) const { return segment_first_point_[seg]; }
  size_t segment_count() const { return segment_first_point_.size(); }
  uint64_t tile_entries() const { return tile_segments_.size(); }
  uint64_t memory_bytes() const;

  // Calls visit(const Fragment&) for every fragment of `tile`, segments in index order, texels
  // in row order within each segment.
  template <class Visit>
  void rasterize_tile(uint32_t tile, Visit&& visit) const;

 private:
  template <class Visit>
  void rasterize_segment(uint32_t seg, int tx0, int ty0, int tx1, int ty1, Visit& visit) const;

  void bin_segments(uint64_t memory_limit_bytes);

  int width_, height_;
  int tiles_x_, tiles_y_;
  const std::vector<float>* opaque_depth_ = nullptr;
  float sigma_;
  float support_;                            // 3 sigma: the Gaussian tail beyond is dropped (0.27% of a
                                             // thin strand's coverage)
  const float* cdf_;                         // texel::gaussian_cdf_table()
  std::vector<ProjectedPoint> points_;
  std::vector<uint32_t> segment_first_point_;  // segment i joins points p and p + 1
  std::vector<uint32_t> tile_offsets_;       // tile_count() + 1
  std::vector<uint32_t> tile_segments_;      // segment indices per tile, ascending
};

// Fragments below this opacity are dropped; every method sees the same fragment set.
constexpr float kMinFragmentOpacity = 1e-6f;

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
  const ProjectedPoint& p0 = points_[segment_first_point_[seg]];
  const ProjectedPoint& p1 = points_[segment_first_point_[seg] + 1];
  const float ex = p1.x - p0.x, ey = p1.y - p0.y;
  const float len2 = ex * ex + ey * ey;
  if (!(len2 > 1e-12f)) return;  // seen end-on or zero length: no projected area along the light
  const float len = std::sqrt(len2);
  const float inv_len = 1.0f / len;
  const float ux = ex * inv_len, uy = ey * inv_len;  // unit direction along the ribbon
  const bool perspective = p0.inv_z != 1.0f || p1.inv_z != 1.0f;
  const float max_half_width = 0.5f * std::max(p0.width, p1.width);
  const float reach = max_half_width + support_;
  const float inv_sigma = 1.0f / sigma_;
  const float* cdf = cdf_;
  // The ribbon is the intersection of two slabs in texel space: |across| <= reach and
  // -support <= along <= len + support. Each row gets the x-span where both hold, so long
  // diagonal segments do not scan their whole bounding box.
  const auto clip = [](float v, int lo, int hi) { return int(std::min(std::max(v, float(lo)), float(hi))); };
  // Rows: the rectangle's corners lie support |uy| + reach |ux| beyond the end points in y (a
  // margin of just `reach` would cut the corners off diagonal ribbons).
  const float reach_y = support_ * std::fabs(uy) + reach * std::fabs(ux);
  const int y_lo = clip(std::floor(std::min(p0.y, p1.y) - reach_y), ty0, ty1);
  const int y_hi = clip(std::ceil(std::max(p0.y, p1.y) + reach_y), ty0, ty1);
  for (int y = y_lo; y < y_hi; ++y) {
    const float cy = float(y) + 0.5f - p0.y;
    float lo = float(tx0) + 0.5f - p0.x, hi = float(tx1) - 0.5f - p0.x;  // texel centres, relative to p0
    // across = cx * uy - cy * ux in [-reach, reach]
    if (std::fabs(uy) > 1e-6f) {
      const float a = (cy * ux - reach) / uy, b = (cy * ux + reach) / uy;
      lo = std::max(lo, std::min(a, b)), hi = std::min(hi, std::max(a, b));
    } else if (std::fabs(cy) > reach) {
      continue;
    }
    // along = cx * ux + cy * uy in [-support, len + support]
    if (std::fabs(ux) > 1e-6f) {
      const float a = (-support_ - cy * uy) / ux, b = (len + support_ - cy * uy) / ux;
      lo = std::max(lo, std::min(a, b)), hi = std::min(hi, std::max(a, b));
    }
    if (lo > hi) continue;
    const int x_lo = clip(std::ceil(lo + p0.x - 0.5f), tx0, tx1);
    const int x_hi = clip(std::floor(hi + p0.x - 0.5f) + 1.0f, tx0, tx1);
    for (int x = x_lo; x < x_hi; ++x) {
      const float cx = float(x) + 0.5f - p0.x;
      const float along = cx * ux + cy * uy;  // texels from p0 along the segment
      const float across = std::fabs(cx * uy - cy * ux);
      if (along < -support_ || along > len + support_ || across > reach) continue;  // float edge cases
      const float t = std::min(std::max(along * inv_len, 0.0f), 1.0f);
      const float half_width = 0.5f * (p0.width + t * (p1.width - p0.width));
      const float opacity = p0.opacity + t * (p1.opacity - p0.opacity);
      // Box (strand width) x box (segment length), both convolved with the Gaussian footprint.
      const float cover_across = texel::gaussian_cdf(cdf, (half_width - across) * inv_sigma) -
                                 texel::gaussian_cdf(cdf, (-half_width - across) * inv_sigma);
      const float cover_along = (along > support_ && along < len - support_)
                                    ? 1.0f
                                    : texel::gaussian_cdf(cdf, (len - along) * inv_sigma) -
                                          texel::gaussian_cdf(cdf, -along * inv_sigma);
      const float a = opacity * cover_across * cover_along;
      if (a < kMinFragmentOpacity) continue;
      Fragment f;
      f.texel = uint32_t(y) * uint32_t(width_) + uint32_t(x);
      // Perspective-correct depth at the nearest point: 1/z is linear in screen space.
      float depth;
      if (perspective) {
        const float q = p0.inv_z + t * (p1.inv_z - p0.inv_z);
        depth = (p0.depth * p0.inv_z + t * (p1.depth * p1.inv_z - p0.depth * p0.inv_z)) / q;
      } else {
        depth = p0.depth + t * (p1.depth - p0.depth);
      }
      if (opaque_depth_ && depth > (*opaque_depth_)[f.texel]) continue;  // hidden behind a mesh
      f.depth = depth;
      f.a = a;
      f.b = texel::optical_weight(a);
      f.segment = seg;
      f.t = t;
      f.core = across <= std::max(half_width, 0.5f) && along >= 0.0f && along < len;
      visit(f);
    }
  }
}

}  // namespace hs::cpu
