// What the setup passes share (bin_project, bin_tiles, bin_offsets, bin_sort): the projection of
// this build and the tile lists they write. The passes replace the host's projection and binning
// (hs::cpu::SegmentRaster's constructor) step for step: project every point, count each
// segment's tiles, prefix-sum the counts into CSR offsets, fill the lists, sort each list by
// segment index. The sort makes the lists exactly the CPU's (the fill's atomics leave them in
// any order), so every later pass sums each texel's fragments in the CPU's order.
#ifndef HS_BIN_COMMON_GLSL
#define HS_BIN_COMMON_GLSL

#include "raster_shared.h"

layout(push_constant) uniform PassParamsBlock { PassParams params; };

layout(std430, set = 0, binding = HS_BINDING_PROJECTION) readonly buffer ProjectionBuffer {
  GpuProjection projection;
};

// The invocation's item in a 1D dispatch spread over x and y (GpuPassRunner::dispatch).
uint dispatch_index() { return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 256u + gl_LocalInvocationID.x; }

// SegmentRaster's segment_tile_range: the tiles (inclusive) a segment's ribbon can touch, or
// false if it misses the raster.
bool segment_tile_range(GpuPoint a, GpuPoint b, float support, int width, int height, out ivec4 range) {
  range = ivec4(0);
  precise float reach = 0.5 * max(a.width, b.width) + support;
  precise float ex = b.x - a.x, ey = b.y - a.y;
  precise float len = sqrt(ex * ex + ey * ey);
  precise float ux = len > 0.0 ? abs(ex) / len : 1.0, uy = len > 0.0 ? abs(ey) / len : 1.0;
  precise float mx = support * ux + reach * uy, my = support * uy + reach * ux;
  precise float x0 = min(a.x, b.x) - mx, x1 = max(a.x, b.x) + mx;
  precise float y0 = min(a.y, b.y) - my, y1 = max(a.y, b.y) + my;
  if (!(x1 >= 0.0 && y1 >= 0.0 && x0 < float(width) && y0 < float(height))) return false;  // also NaN
  range.x = int(max(x0, 0.0)) / HS_TILE_SIZE;
  range.y = int(max(y0, 0.0)) / HS_TILE_SIZE;
  range.z = int(min(x1, float(width - 1))) / HS_TILE_SIZE;
  range.w = int(min(y1, float(height - 1))) / HS_TILE_SIZE;
  return true;
}

#endif  // HS_BIN_COMMON_GLSL
