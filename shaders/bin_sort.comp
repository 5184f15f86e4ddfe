// Setup pass "bin sort": one workgroup per tile sorts the tile's segment list ascending, so the
// lists equal SegmentRaster's (which std::sorts each one). A bitonic sort in the form whose every
// compare-exchange puts the smaller key first (the first step of each merge compares mirrored
// pairs), so a list of any length sorts as if padded with +infinity: pairs reaching past the end
// are skipped. Lists up to 4096 entries are sorted in shared memory, longer ones in place.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_TILE_OFFSETS) readonly buffer TileOffsetsBuffer {
  uint tile_offsets[];
};
layout(std430, set = 0, binding = HS_BINDING_TILE_SEGMENTS) coherent buffer TileSegmentsBuffer {
  uint tile_segments[];
};

const uint kSharedKeys = 4096u;
shared uint s_keys[kSharedKeys];

// The pair of compare-exchange i (of N / 2) in the step of merge size k and distance j: j = 0
// is the mirrored first step.
uvec2 pair_of(uint i, uint k, uint j) {
  if (j == 0u) {
    const uint half_k = k >> 1u, block = (i / half_k) * k, off = i % half_k;
    return uvec2(block + off, block + k - 1u - off);
  }
  const uint a = (i / j) * 2u * j + (i % j);
  return uvec2(a, a + j);
}

uint g_begin, g_n;
bool g_in_shared;

// One step of the network over all N / 2 pairs, then a workgroup barrier.
void compare_step(uint N, uint k, uint j) {
  for (uint i = gl_LocalInvocationIndex; i < N / 2u; i += 256u) {
    const uvec2 ab = pair_of(i, k, j);
    if (ab.y < g_n) {
      if (g_in_shared) {
        const uint x = s_keys[ab.x], y = s_keys[ab.y];
        if (x > y) s_keys[ab.x] = y, s_keys[ab.y] = x;
      } else {
        const uint x = tile_segments[g_begin + ab.x], y = tile_segments[g_begin + ab.y];
        if (x > y) tile_segments[g_begin + ab.x] = y, tile_segments[g_begin + ab.y] = x;
      }
    }
  }
  memoryBarrierBuffer();
  barrier();
}

void main() {
  const uint tile = gl_WorkGroupID.y * uint(params.tiles_x) + gl_WorkGroupID.x;
  g_begin = tile_offsets[tile];
  g_n = tile_offsets[tile + 1u] - g_begin;
  if (g_n < 2u) return;  // uniform: every invocation of the workgroup reads the same n
  const uint lane = gl_LocalInvocationIndex;
  const uint N = 1u << uint(findMSB(g_n - 1u) + 1);
  g_in_shared = g_n <= kSharedKeys;
  if (g_in_shared) {
    for (uint i = lane; i < g_n; i += 256u) s_keys[i] = tile_segments[g_begin + i];
    barrier();
  }
  for (uint k = 2u; k <= N; k <<= 1u) {
    compare_step(N, k, 0u);  // the mirrored step (distance k / 2)
    for (uint j = k >> 2u; j >= 1u; j >>= 1u) compare_step(N, k, j);
  }
  if (g_in_shared)
    for (uint i = lane; i < g_n; i += 256u) tile_segments[g_begin + i] = s_keys[i];
}
