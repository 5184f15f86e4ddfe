// Setup passes "bin count" and (HS_FILL) "bin fill", one invocation per segment, as
// SegmentRaster::bin_segments: count the tiles each segment's ribbon can touch (atomically, per
// tile), then, after bin_offsets turned the counts into cursors, write the segment into each
// tile's list. The fill's order is arbitrary; bin_sort restores the CPU's. Under
// HS_FLAG_BIN_TRIANGLES the items are mesh_setup's screen triangles instead.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"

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

// The tiles of the pixels triangle_raster.cpp visits for a screen triangle (its pixel-centre
// bounds, clamped to the raster), or false if none.
bool triangle_tile_range(GpuScreenTriangle st, int width, int height, out ivec4 range) {
  range = ivec4(0);
  if (st.valid == 0u) return false;
  precise float fx0 = max(0.0, min(st.x0, min(st.x1, st.x2)) - 0.5);
  precise float fx1 = min(float(width - 1), max(st.x0, max(st.x1, st.x2)) - 0.5);
  const float fy0 = max(0.0, ceil(st.min_y - 0.5)), fy1 = min(float(height - 1), floor(st.max_y - 0.5));
  if (fx0 > fx1 || fy0 > fy1) return false;
  range = ivec4(int(ceil(fx0)), int(fy0), int(floor(fx1)), int(fy1)) / HS_TILE_SIZE;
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
