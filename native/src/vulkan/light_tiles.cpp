#include "vulkan/light_tiles.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include <tbb/parallel_for.h>

#include "core/error.h"

namespace hs::vk {
namespace {

using cpu::kTileSize;
using cpu::ProjectedPoint;

// segment_raster.cpp's segment_tile_range: the tiles (inclusive) a segment's ribbon can touch.
bool segment_tile_range(const ProjectedPoint& a, const ProjectedPoint& b, float support, int width,
                        int height, int range[4]) {
  const float reach = 0.5f * std::max(a.width, b.width) + support;
  const float ex = b.x - a.x, ey = b.y - a.y, len = std::sqrt(ex * ex + ey * ey);
  const float ux = len > 0.0f ? std::fabs(ex) / len : 1.0f, uy = len > 0.0f ? std::fabs(ey) / len : 1.0f;
  const float mx = support * ux + reach * uy, my = support * uy + reach * ux;
  const float x0 = std::min(a.x, b.x) - mx, x1 = std::max(a.x, b.x) + mx;
  const float y0 = std::min(a.y, b.y) - my, y1 = std::max(a.y, b.y) + my;
  if (!(x1 >= 0.0f && y1 >= 0.0f && x0 < float(width) && y0 < float(height))) return false;
  range[0] = int(std::max(x0, 0.0f)) / kTileSize;
  range[1] = int(std::max(y0, 0.0f)) / kTileSize;
  range[2] = int(std::min(x1, float(width - 1))) / kTileSize;
  range[3] = int(std::min(y1, float(height - 1))) / kTileSize;
  return true;
}

// segment_raster.cpp's project_for_light.
std::vector<ProjectedPoint> project_for_light(const std::vector<const Strands*>& hair, const LightView& view,
                                              const Settings& settings) {
  size_t n_points = 0;
  for (const Strands* s : hair) n_points += s->point_count();
  if (n_points >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^32 hair points");
  std::vector<ProjectedPoint> points(n_points);
  size_t base = 0;
  for (const Strands* s : hair) {
    tbb::parallel_for(size_t(0), s->point_count(), [&](size_t i) {
      const LightSample ls = view.project(s->points[i]);
      ProjectedPoint& p = points[base + i];
      p.x = ls.x, p.y = ls.y, p.depth = ls.depth, p.inv_z = ls.inv_view_z;
      p.width = 2.0f * s->radius[i] * view.texels_per_unit(ls.inv_view_z);
      p.opacity = std::min(1.0f, s->opacity[i] * settings.opacity_scale);
    });
    base += s->point_count();
  }
  return points;
}

}  // namespace

uint64_t LightTiles::memory_bytes() const {
  return points.size() * sizeof(ProjectedPoint) + segment_first_point.size() * sizeof(uint32_t) +
         tile_offsets.size() * sizeof(uint32_t) + tile_segments.size() * sizeof(uint32_t);
}

LightTiles bin_light_tiles(const std::vector<const Strands*>& hair, const LightView& view,
                           const Settings& settings, uint64_t memory_limit_bytes) {
  const float kernel_width = settings.kernel_width;
  if (!(kernel_width > 0.0f && kernel_width <= 64.0f))
    fail(Status::InvalidArgument, "kernel_width must be in (0, 64] texels");
  LightTiles t;
  t.width = t.height = view.resolution();
  if (t.width <= 0) fail(Status::InvalidArgument, "raster size must be positive");
  t.tiles_x = (t.width + kTileSize - 1) / kTileSize;
  t.tiles_y = (t.height + kTileSize - 1) / kTileSize;
  t.points = project_for_light(hair, view, settings);
  t.segment_first_point = cpu::segment_first_points(hair);
  if (t.segment_first_point.empty())
    fail(Status::InvalidArgument,
         "the scene has no hair segments to cast shadows (every strand is empty or has "
         "one point)");

  // Count, prefix-sum, fill, then sort each tile's list (bin_segments in segment_raster.cpp).
  const float support = 3.0f * kernel_width;
  const size_t n_segments = t.segment_first_point.size();
  const uint32_t n_tiles = t.tile_count();
  std::vector<std::atomic<uint32_t>> counts(n_tiles);
  for (auto& c : counts) c.store(0, std::memory_order_relaxed);
  std::atomic<uint64_t> total{0};
  tbb::parallel_for(size_t(0), n_segments, [&](size_t i) {
    int r[4];
    const uint32_t p = t.segment_first_point[i];
    if (!segment_tile_range(t.points[p], t.points[p + 1], support, t.width, t.height, r)) return;
    uint64_t n = 0;
    for (int ty = r[1]; ty <= r[3]; ++ty)
      for (int tx = r[0]; tx <= r[2]; ++tx)
        counts[size_t(ty) * size_t(t.tiles_x) + size_t(tx)].fetch_add(1), ++n;
    total.fetch_add(n, std::memory_order_relaxed);
  });
  const uint64_t entries = total.load();
  const uint64_t bytes = entries * sizeof(uint32_t) + t.points.size() * sizeof(ProjectedPoint);
  if (bytes > memory_limit_bytes || entries >= (uint64_t(1) << 32))
    fail(Status::OutOfMemory, "the segment tile lists need " + std::to_string(bytes >> 20) +
                                  " MiB, over memory_limit_mb; lower the resolution or kernel_width");
  t.tile_offsets.assign(n_tiles + 1, 0);
  for (uint32_t i = 0; i < n_tiles; ++i) t.tile_offsets[i + 1] = t.tile_offsets[i] + counts[i].load();
  t.tile_segments.resize(entries);
  std::vector<std::atomic<uint32_t>> cursor(n_tiles);
  for (uint32_t i = 0; i < n_tiles; ++i) cursor[i].store(t.tile_offsets[i], std::memory_order_relaxed);
  tbb::parallel_for(size_t(0), n_segments, [&](size_t i) {
    int r[4];
    const uint32_t p = t.segment_first_point[i];
    if (!segment_tile_range(t.points[p], t.points[p + 1], support, t.width, t.height, r)) return;
    for (int ty = r[1]; ty <= r[3]; ++ty)
      for (int tx = r[0]; tx <= r[2]; ++tx)
        t.tile_segments[cursor[size_t(ty) * size_t(t.tiles_x) + size_t(tx)].fetch_add(1)] = uint32_t(i);
  });
  tbb::parallel_for(uint32_t(0), n_tiles, [&](uint32_t i) {
    std::sort(t.tile_segments.begin() + t.tile_offsets[i], t.tile_segments.begin() + t.tile_offsets[i + 1]);
  });
  return t;
}

}  // namespace hs::vk
