// Setup pass "bin offsets", one workgroup: the exclusive prefix sum of the per-tile counts into
// the CSR offsets (SegmentRaster's tile_offsets), the counts turned into fill cursors, and, for
// the host, the total entries, the densest tile's count and whether the total overflowed 32 bits.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_TILE_COUNTS) buffer TileCountsBuffer { uint tile_counts[]; };
layout(std430, set = 0, binding = HS_BINDING_TILE_OFFSETS) writeonly buffer TileOffsetsBuffer {
  uint tile_offsets[];
};

shared uint s_sum[256];
shared uint s_max[256];
shared uint s_overflow;

void main() {
  const uint lane = gl_LocalInvocationIndex;
  const uint n = uint(params.tiles_x) * uint((params.height + HS_TILE_SIZE - 1) / HS_TILE_SIZE);
  const uint chunk = (n + 255u) / 256u;
  const uint begin = min(lane * chunk, n), end = min(begin + chunk, n);
  if (lane == 0u) s_overflow = 0u;
  uint sum = 0u, densest = 0u, overflow = 0u;
  for (uint i = begin; i < end; ++i) {
    const uint c = tile_counts[i];
    const uint next = sum + c;
    overflow |= next < sum ? 1u : 0u;
    sum = next;
    densest = max(densest, c);
  }
  s_sum[lane] = sum;
  s_max[lane] = densest;
  barrier();
  if (overflow != 0u) atomicOr(s_overflow, 1u);
  // Inclusive scan of the chunk sums (Hillis-Steele), and the maximum.
  for (uint d = 1u; d < 256u; d <<= 1u) {
    const uint add = lane >= d ? s_sum[lane - d] : 0u;
    const uint m = lane >= d ? s_max[lane - d] : 0u;
    barrier();
    const uint next = s_sum[lane] + add;
    if (next < add) atomicOr(s_overflow, 1u);
    s_sum[lane] = next;
    s_max[lane] = max(s_max[lane], m);
    barrier();
  }
  uint offset = lane > 0u ? s_sum[lane - 1u] : 0u;
  for (uint i = begin; i < end; ++i) {
    const uint c = tile_counts[i];
    tile_offsets[i] = offset;
    tile_counts[i] = offset;  // the fill's cursor
    offset += c;
  }
  if (lane == 255u) {
    tile_offsets[n] = s_sum[255];
    tile_counts[n] = s_sum[255];
    tile_counts[n + 1u] = s_max[255];
    tile_counts[n + 2u] = s_overflow;
  }
}
