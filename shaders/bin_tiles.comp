// Setup passes "bin count" and (HS_FILL) "bin fill", one invocation per segment, as
// SegmentRaster::bin_segments: count the tiles each segment's ribbon can touch (atomically, per
// tile), then, after bin_offsets turned the counts into cursors, write the segment into each
// tile's list. The fill's order is arbitrary; bin_sort restores the CPU's. Under
// HS_FLAG_BIN_TRIANGLES the items are mesh_setup's screen triangles instead.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"
#include "triangle_raster_shared.h"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_POINTS) readonly buffer PointsBuffer { GpuPoint points[]; };
layout(std430, set = 0, binding = HS_BINDING_SEGMENTS) readonly buffer SegmentsBuffer {
  uint segment_first_point[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_COUNTS) buffer TileCountsBuffer { uint tile_counts[]; };
layout(std430, set = 0, binding = HS_BINDING_STATUS) buffer StatusBuffer { uint pass_status[]; };
#ifdef HS_FILL
layout(std430, set = 0, binding = HS_BINDING_TILE_SEGMENTS) writeonly buffer TileSegmentsBuffer {
  uint tile_segments[];
};
#endif

layout(std430, set = 0, binding = HS_BINDING_SCREEN_TRIANGLES) readonly buffer ScreenTrianglesBuffer {
  GpuScreenTriangle screen_triangles[];
};

// The tiles of the pixels a screen triangle can cover (triangle_raster_shared.h), or false if none.
bool triangle_tile_range(GpuScreenTriangle st, int width, int height, out ivec4 range) {
  range = ivec4(0);
  if (st.valid == 0u) return false;
  int x0, y0, x1, y1;
  if (!triangle_pixels(st, width, height, x0, y0, x1, y1)) return false;
  range = ivec4(x0, y0, x1, y1) / HS_TILE_SIZE;
  return true;
}

void main() {
  const uint item = dispatch_index();
  if (item >= projection.segment_count) return;  // segments, or screen triangles
  ivec4 r;
  if ((params.flags & HS_FLAG_BIN_TRIANGLES) != 0u) {
    if (!triangle_tile_range(screen_triangles[item], params.width, params.height, r)) return;
  } else {
    const uint p = segment_first_point[item];
    if (!segment_tile_range(points[p], points[p + 1u], projection.support, params.width, params.height, r.x, r.y, r.z,
                            r.w))
      return;
  }
  uint visited = 0u;  // tiles walked: fewer than the rectangle's if the driver ended the loop early
  for (int ty = r.y; ty <= r.w; ++ty)
    for (int tx = r.x; tx <= r.z; ++tx) {
      ++visited;
      const uint tile = uint(ty) * uint(params.tiles_x) + uint(tx);
#ifdef HS_FILL
      tile_segments[atomicAdd(tile_counts[tile], 1u)] = item;
#else
      atomicAdd(tile_counts[tile], 1u);
#endif
    }
  if (visited != uint(r.z - r.x + 1) * uint(r.w - r.y + 1)) atomicAdd(pass_status[0], 1u);  // refused by the host
}
