#include "cpu/segment_raster.h"

#include <algorithm>
#include <string>

#include <tbb/parallel_for.h>

#include "core/error.h"
#include "projection_shared.h"

namespace hs::cpu {
namespace {
LargeVector<ProjectedPoint> project_for_light(const std::vector<const Strands*>& hair, const LightView& view,
                                              const Settings& settings) {
  size_t n_points = 0;
  for (const Strands* s : hair) n_points += s->point_count();
  if (n_points >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "more than 2^32 hair points");
  LargeVector<ProjectedPoint> points(n_points);
  size_t base = 0;
  for (const Strands* s : hair) {
    tbb::parallel_for(size_t(0), s->point_count(), [&](size_t i) {
      points[base + i] = raster::light_point(view.view_matrix(), view.perspective(), view.scale(), view.center_x(),
                                             view.center_y(), view.resolution(), view.near_z(), view.far_z(),
                                             settings.opacity_scale, s->points[i], s->radius[i], s->opacity[i]);
    });
    base += s->point_count();
  }
  return points;
}
}  // namespace

SegmentRaster::SegmentRaster(const std::vector<const Strands*>& hair, const LightView& view,
                             const Settings& settings, uint64_t memory_limit_bytes)
    : SegmentRaster(project_for_light(hair, view, settings), segment_first_points(hair), view.resolution(),
                    view.resolution(), settings.kernel_width, memory_limit_bytes) {}

SegmentRaster::SegmentRaster(const std::vector<ProjectedPoint>& points, std::vector<uint32_t> segment_first_point,
                             int width, int height, float kernel_width, uint64_t memory_limit_bytes)
    : SegmentRaster(LargeVector<ProjectedPoint>(points.begin(), points.end()), std::move(segment_first_point), width,
                    height, kernel_width, memory_limit_bytes) {}

SegmentRaster::SegmentRaster(LargeVector<ProjectedPoint> points, std::vector<uint32_t> segment_first_point,
                             int width, int height, float kernel_width, uint64_t memory_limit_bytes)
    : width_(width),
      height_(height),
      tiles_x_((width + kTileSize - 1) / kTileSize),
      tiles_y_((height + kTileSize - 1) / kTileSize),
      sigma_(kernel_width),
      support_(3.0f * kernel_width),
      cdf_(texel::gaussian_cdf_table().value),
      points_(std::move(points)),
      segment_first_point_(std::move(segment_first_point)) {
  if (!(kernel_width > 0.0f && kernel_width <= 64.0f))
    fail(Status::InvalidArgument, "kernel_width must be in (0, 64] texels");
  if (width <= 0 || height <= 0) fail(Status::InvalidArgument, "raster size must be positive");
  if (segment_first_point_.empty())
    fail(Status::InvalidArgument, "the scene has no hair segments to cast shadows (every strand is empty or has "
                                  "one point)");
  bin_segments(memory_limit_bytes);
}

// Bin segments into tiles: count, prefix-sum, fill. The segments are cut into contiguous chunks,
// each counted and filled by one task with its own counters (no atomics shared between threads)
// and its own place in every tile's list, chunks in segment order: each list comes out ascending,
// the same for any schedule and any number of chunks, with no sort.
void SegmentRaster::bin_segments(uint64_t memory_limit_bytes) {
  const size_t n_segments = segment_first_point_.size();
  const uint32_t n_tiles = tile_count();
  // Enough chunks for the threads to share, their counters bounded (4 Mi entries, 16 MiB).
  constexpr size_t kMaxChunks = 16, kMaxCounters = size_t(1) << 22, kMinChunkSegments = 4096;
  const size_t n_chunks = std::max<size_t>(
      1, std::min({kMaxChunks, kMaxCounters / n_tiles, (n_segments + kMinChunkSegments - 1) / kMinChunkSegments}));
  const auto chunk_begin = [&](size_t c) { return n_segments * c / n_chunks; };
  std::vector<uint32_t> counts(n_chunks * size_t(n_tiles), 0);  // chunk c's count for tile t at c * n_tiles + t
  std::vector<uint64_t> chunk_entries(n_chunks, 0);
  const auto for_each_tile = [&](size_t i, auto&& f) {
    int r[4];
    const uint32_t p = segment_first_point_[i];
    if (!raster::segment_tile_range(points_[p], points_[p + 1], support_, width_, height_, r[0], r[1], r[2], r[3]))
      return;
    for (int ty = r[1]; ty <= r[3]; ++ty)
      for (int tx = r[0]; tx <= r[2]; ++tx) f(size_t(ty) * size_t(tiles_x_) + size_t(tx));
  };
  tbb::parallel_for(size_t(0), n_chunks, [&](size_t c) {
    uint32_t* const count = counts.data() + c * n_tiles;
    uint64_t n = 0;
    for (size_t i = chunk_begin(c); i < chunk_begin(c + 1); ++i) for_each_tile(i, [&](size_t t) { ++count[t], ++n; });
    chunk_entries[c] = n;
  });
  uint64_t entries = 0;
  for (uint64_t n : chunk_entries) entries += n;
  const uint64_t bytes = entries * sizeof(uint32_t) + points_.size() * sizeof(ProjectedPoint);
  if (bytes > memory_limit_bytes || entries >= (uint64_t(1) << 32))
    fail_over_limit("the segment tile lists need " + std::to_string(bytes >> 20) +
                                  " MiB, over memory_limit_mb; lower the resolution or kernel_width");
  // Each chunk's counts become its first slot in each tile's list.
  tile_offsets_.assign(n_tiles + 1, 0);
  for (uint32_t t = 0; t < n_tiles; ++t) {
    uint32_t at = tile_offsets_[t];
    for (size_t c = 0; c < n_chunks; ++c) {
      const uint32_t n = counts[c * n_tiles + t];
      counts[c * n_tiles + t] = at;
      at += n;
    }
    tile_offsets_[t + 1] = at;
  }
  tile_segments_.resize(entries);
  tbb::parallel_for(size_t(0), n_chunks, [&](size_t c) {
    uint32_t* const cursor = counts.data() + c * n_tiles;
    for (size_t i = chunk_begin(c); i < chunk_begin(c + 1); ++i)
      for_each_tile(i, [&](size_t t) { tile_segments_[cursor[t]++] = uint32_t(i); });
  });
}

uint64_t SegmentRaster::memory_bytes() const {
  return points_.size() * sizeof(ProjectedPoint) + segment_first_point_.size() * sizeof(uint32_t) +
         tile_offsets_.size() * sizeof(uint32_t) + tile_segments_.size() * sizeof(uint32_t);
}

}  // namespace hs::cpu
