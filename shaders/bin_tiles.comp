// Setup passes "bin count" and (HS_FILL) "bin fill", one invocation per segment, as
// SegmentRaster::bin_segments: count the tiles each segment's ribbon can touch (atomically, per
// tile), then, after bin_offsets turned the counts into cursors, write the segment into each
// tile's list. The fill's order is arbitrary; bin_sort restores the CPU's.
#version 460
#extension GL_GOOGLE_include_directive : require
#include "bin_common.glsl"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_POINTS) readonly buffer PointsBuffer { GpuPoint points[]; };
layout(std430, set = 0, binding = HS_BINDING_SEGMENTS) readonly buffer SegmentsBuffer {
  uint segment_first_point[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_COUNTS) buffer TileCountsBuffer { uint tile_counts[]; };
#ifdef HS_FILL
layout(std430, set = 0, binding = HS_BINDING_TILE_SEGMENTS) writeonly buffer TileSegmentsBuffer {
  uint tile_segments[];
};
#endif

void main() {
  const uint seg = dispatch_index();
  if (seg >= projection.segment_count) return;
  const uint p = segment_first_point[seg];
  ivec4 r;
  if (!segment_tile_range(points[p], points[p + 1u], projection.support, params.width, params.height, r)) return;
  for (int ty = r.y; ty <= r.w; ++ty)
    for (int tx = r.x; tx <= r.z; ++tx) {
      const uint tile = uint(ty) * uint(params.tiles_x) + uint(tx);
#ifdef HS_FILL
      tile_segments[atomicAdd(tile_counts[tile], 1u)] = seg;
#else
      atomicAdd(tile_counts[tile], 1u);
#endif
    }
}
