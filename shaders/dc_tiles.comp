// dc's (and, with HS_FUSED, dc-fused's) whole plan as one tile program: one 8x8 workgroup per
// block of a 16x16 tile, which rasterizes the tile's segments for its 64 texels once into
// per-texel fragment lists in shared memory and then runs every pass as a sweep over them.
//
//   walk 1: depth range and each texel's fragment count (the "depth range" pass);
//   then walk 2 fills the lists in segment order, and the cluster means, means, cluster spread,
//   bins and histogram run over them. The lists are in shared memory when the block's fragments
//   fit HS_BLOCK_FRAGMENTS (and params.block_fragments, a test's lower budget); else in a region
//   of the spill buffer (HS_BINDING_SPILL) that the block reserves with a compare-and-swap on a
//   cursor, while the buffer has room for all of them; else (the fallback) each geometry pass
//   re-walks the segments as its own shader does. Either way each texel sees its fragments in the
//   CPU's order, and the per-texel steps are the passes' own (texel_math_shared.h), so the map
//   equals the pass-per-dispatch path's to the bit. Which blocks get the spill buffer's room
//   depends on the order blocks reach the cursor; the maps do not.
//
// The depth range, sums, means and counts stay in registers: only the map (and the spilled
// lists) is written. HS_BINDING_STATUS counts the blocks of each kind (HS_STATUS_*).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "raster_shared.h"
#define HS_WALK_KINDS
#define HS_GROUP_SIDE HS_BLOCK_SIDE
#define HS_RASTER_BATCH HS_BLOCK_BATCH
#include "tile_raster.glsl"

#ifndef HS_BLOCK_FRAGMENTS
#error "HS_BLOCK_FRAGMENTS: the shared fragment lists' capacity (CMake sets it per permutation)"
#endif

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelsBuffer { float texels[]; };
// The spilled blocks' lists, (depth, b) per fragment: each invocation reads back only what it wrote.
layout(std430, set = 0, binding = HS_BINDING_SPILL) buffer SpillBuffer { vec2 spill[]; };

// The block's fragments, texel by texel (CSR by s_offset), in segment order within a texel.
shared float s_depth[HS_BLOCK_FRAGMENTS];
shared float s_b[HS_BLOCK_FRAGMENTS];
shared uint s_offset[HS_GROUP_INVOCATIONS + 1];
// Where the block keeps its lists (BLOCK_*), and a spilled block's first fragment in the spill buffer.
shared uint s_block_kind, s_spill_base;
#define BLOCK_SHARED 0u
#define BLOCK_SPILLED 1u
#define BLOCK_REWALKED 2u

// What visit() does with a fragment: the walk in progress, a constant at every call.
#define WALK_RANGE 0
#define WALK_FILL 1
#define WALK_MEANS 2
#define WALK_SPREAD 3
#define WALK_HISTOGRAM 4

int g_K;
uint g_count;   // walk 1: the texel's fragments; walk 2: the next free entry of its list
bool g_spilled;     // walk 2: the lists are in the spill buffer, from g_spill_base
uint g_spill_base;
float g_z_min, g_z_max;
float g_c[HS_MAX_K], g_W[HS_MAX_K], g_M[HS_MAX_K];  // fused: M' about the centres in g_M
#ifdef HS_FUSED
float g_Q[HS_MAX_K];
#else
float g_S[HS_MAX_K];
#endif
int g_n;  // non-empty clusters
float g_mu[HS_MAX_K], g_L[HS_MAX_K], g_R[HS_MAX_K], g_B[HS_MAX_K];

// The geometry passes' per-fragment steps: cluster_means.comp, cluster_spread.comp, histogram.comp.
void add_means(float d, float b) {
#ifdef HS_FUSED
  HS_ADD_TO_CLUSTER_MOMENTS(g_c, g_K, d, b, g_W, g_M, g_Q);
#else
  HS_ADD_TO_CLUSTER_MEANS(g_c, g_K, d, b, g_W, g_M);
#endif
}
#ifndef HS_FUSED
void add_spread(float d, float b) { HS_ADD_TO_CLUSTER_SPREAD(g_mu, g_n, d, b, g_W, g_S); }
#endif
void add_histogram(float d, float b) {
  const int k = histogram_bin(g_L, g_R, g_mu, g_n, d);
  g_B[k] += b;
}

void visit(int walk, Fragment f) {
  if (walk == WALK_RANGE) {
    g_z_min = min(g_z_min, f.depth);
    g_z_max = max(g_z_max, f.depth);
    ++g_count;
  } else if (walk == WALK_FILL) {
    if (g_spilled) {
      spill[g_spill_base + g_count] = vec2(f.depth, f.b);
    } else {
      s_depth[g_count] = f.depth;
      s_b[g_count] = f.b;
    }
    ++g_count;
  } else if (walk == WALK_MEANS) {
    add_means(f.depth, f.b);
#ifndef HS_FUSED
  } else if (walk == WALK_SPREAD) {
    add_spread(f.depth, f.b);
#endif
  } else {
    add_histogram(f.depth, f.b);
  }
}

// One sweep over the invocation's own list (`walk` as visit() would take it), in shared memory or
// (`spilled`, a constant at each call: each call keeps one kind of load) in the spill buffer;
// counts its iterations so that a driver ending the loop early is refused like a cut walk.
void sweep(int walk, uint begin, uint end, bool owner, bool spilled) {
  uint swept = 0u;
  for (uint j = begin; j < end; ++j) {
    ++swept;
    float d, b;
    if (spilled) {
      const vec2 f = spill[g_spill_base + j];
      d = f.x, b = f.y;
    } else {
      d = s_depth[j], b = s_b[j];
    }
    if (walk == WALK_MEANS) add_means(d, b);
#ifndef HS_FUSED
    else if (walk == WALK_SPREAD) add_spread(d, b);
#endif
    else add_histogram(d, b);
  }
  if (owner && swept != end - begin) atomicAdd(pass_status[HS_STATUS_LOOPS_CUT], 1u);
}

void main() {
  // Blocks past the raster's edge (a partial tile's) own no texel: the whole workgroup leaves,
  // counting no fragment.
  if (int(gl_WorkGroupID.x) * HS_GROUP_SIDE >= params.width || int(gl_WorkGroupID.y) * HS_GROUP_SIDE >= params.height) {
    if (gl_LocalInvocationIndex == 0u && (params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u)
      tile_fragments[gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x] = 0u;
    return;
  }
  g_K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  const uint lane = gl_LocalInvocationIndex;

  // "depth range" (depth_range.comp), counting each texel's fragments.
  g_z_min = HS_NO_FRAGMENT_DEPTH;
  g_z_max = -1.0;
  g_count = 0u;
  rasterize_tile_walk(WALK_RANGE, (params.flags & HS_FLAG_COUNT_FRAGMENTS) != 0u, true);
  s_offset[lane + 1u] = g_count;
  barrier();
  if (lane == 0u) {
    s_offset[0] = 0u;
    for (uint i = 1u; i <= uint(HS_GROUP_INVOCATIONS); ++i) s_offset[i] += s_offset[i - 1u];
    const uint total = s_offset[HS_GROUP_INVOCATIONS];
    atomicMax(pass_status[HS_STATUS_BLOCK_PEAK], total);
    const uint budget = params.block_fragments != 0u ? min(params.block_fragments, uint(HS_BLOCK_FRAGMENTS))
                                                     : uint(HS_BLOCK_FRAGMENTS);
    uint kind = BLOCK_SHARED, base = 0u;
    if (total > budget) {
      // Reserve [base, base + total) of the spill buffer if it has room after the blocks before.
      // A compare-and-swap, not an add: a block that does not fit leaves the cursor as it was
      // (so a smaller one after it may still fit), and the cursor never passes the capacity.
      atomicAdd(pass_status[HS_STATUS_SPILL_WANTED], total);
      kind = BLOCK_REWALKED;
      const uint capacity = params.spill_capacity;
      uint seen = 0u;  // the cursor as last read: a failed swap returns its current value
      for (uint tries = 0u; tries < uint(HS_SPILL_TRIES) && kind == BLOCK_REWALKED; ++tries) {
        if (seen > capacity || total > capacity - seen) break;
        const uint was = atomicCompSwap(pass_status[HS_STATUS_SPILL_CURSOR], seen, seen + total);
        if (was == seen) {
          kind = BLOCK_SPILLED, base = seen;
        } else {
          seen = was;
        }
      }
    }
    atomicAdd(pass_status[kind == BLOCK_SHARED    ? HS_STATUS_BLOCKS_SHARED
                          : kind == BLOCK_SPILLED ? HS_STATUS_BLOCKS_SPILLED
                                                  : HS_STATUS_BLOCKS_REWALKED],
              1u);
    s_block_kind = kind;
    s_spill_base = base;
  }
  barrier();
  const uint begin = s_offset[lane], end = s_offset[lane + 1u];
  // The same for the whole workgroup: the walks below stay uniform.
  const uint block_kind = s_block_kind;
  const bool kept = block_kind == BLOCK_SHARED, spilled = block_kind == BLOCK_SPILLED;
  g_spilled = spilled;
  g_spill_base = s_spill_base;
  if (kept || spilled) {
    g_count = begin;
    rasterize_tile_walk(WALK_FILL, false, true);  // an invocation reads only its own list: no barrier needed after
  }

  // "cluster means" (cluster_means.comp; fused: "cluster means+spread").
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    g_c[k] = initial_centre(k, g_K, g_z_min, g_z_max, params.init_scale);
    g_W[k] = 0.0, g_M[k] = 0.0;
#ifdef HS_FUSED
    g_Q[k] = 0.0;
#else
    g_S[k] = 0.0;
#endif
    g_mu[k] = 0.0, g_L[k] = 0.0, g_R[k] = 0.0, g_B[k] = 0.0;
  }
  if (kept) {
    sweep(WALK_MEANS, begin, end, owner, false);
  } else if (spilled) {
    sweep(WALK_MEANS, begin, end, owner, true);
  } else {
    rasterize_tile_walk(WALK_MEANS, false, false);  // a fallback walk: rolled
  }

  float sigma[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) sigma[k] = 0.0;
#ifdef HS_FUSED
  // "bins" (bins.comp, HS_FUSED): means and spreads from the moments, then the bin bounds.
  g_n = clusters_from_moments(g_W, g_M, g_Q, g_K, g_z_min, g_z_max, params.init_scale, g_mu, sigma);
  if (g_n > 0) cluster_bins(g_mu, sigma, g_n, g_z_min, g_z_max, g_L, g_R);
#else
  // "means" (means.comp), then "cluster spread" (cluster_spread.comp) about them.
  {
    float W[HS_MAX_K], M[HS_MAX_K];
    [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
      W[k] = k < g_K ? g_W[k] : 0.0;
      M[k] = k < g_K ? g_M[k] : 0.0;
      g_W[k] = 0.0;
    }
    g_n = cluster_means(W, M, g_K, g_mu);
  }
  if (kept) {
    sweep(WALK_SPREAD, begin, end, owner, false);
  } else if (spilled) {
    sweep(WALK_SPREAD, begin, end, owner, true);
  } else {
    rasterize_tile_walk(WALK_SPREAD, false, false);  // a fallback walk: rolled
  }
  // "bins" (bins.comp): the spreads, then the bin bounds.
  {
    float W[HS_MAX_K], S[HS_MAX_K];
    [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
      W[k] = k < g_K ? g_W[k] : 0.0;
      S[k] = k < g_K ? g_S[k] : 0.0;
    }
    cluster_spreads(W, S, g_n, sigma);
    if (g_n > 0) cluster_bins(g_mu, sigma, g_n, g_z_min, g_z_max, g_L, g_R);
  }
#endif
  // The pass-per-dispatch path keeps only the first K entries between passes.
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k >= g_K) g_mu[k] = 0.0, g_L[k] = 0.0, g_R[k] = 0.0;
  }

  // "histogram" (histogram.comp).
  if (kept) {
    sweep(WALK_HISTOGRAM, begin, end, owner, false);
  } else if (spilled) {
    sweep(WALK_HISTOGRAM, begin, end, owner, true);
  } else {
    rasterize_tile_walk(WALK_HISTOGRAM, false, false);  // a fallback walk: rolled
  }
  if (!owner) return;
  const uint t = texel * uint(HS_BINS_STRIDE(g_K));
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k < g_K) {
      texels[t + uint(HS_BINS_LEFT_AT(g_K) + k)] = g_L[k];
      texels[t + uint(HS_BINS_RIGHT_AT(g_K) + k)] = g_R[k];
      texels[t + uint(HS_BINS_WEIGHT_AT(g_K) + k)] = g_B[k];
    }
  }
}
