// dc's (and, with HS_FUSED, dc-fused's) whole plan as one tile program: one 8x8 workgroup per
// block of a 16x16 tile, which rasterizes the tile's segments for its 64 texels once into
// per-texel fragment lists in shared memory and then runs every pass as a sweep over them.
//
//   walk 1: depth range and each texel's fragment count (the "depth range" pass);
//   then, when the block's fragments fit HS_BLOCK_FRAGMENTS (and params.block_fragments, a
//   test's lower budget), walk 2 fills the lists in segment order, and the cluster means,
//   means, cluster spread, bins and histogram run over them; else (the fallback) each geometry
//   pass re-walks the segments as its own shader does. Either way each texel sees its fragments
//   in the CPU's order, and the per-texel steps are the passes' own (texel_math_shared.h), so the
//   map equals the pass-per-dispatch path's to the bit.
//
// The depth range, sums, means and counts stay in registers: only the map is written.
// HS_BINDING_STATUS [1] counts the blocks that fell back, [2] holds the largest block's fragments.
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

// The block's fragments, texel by texel (CSR by s_offset), in segment order within a texel.
shared float s_depth[HS_BLOCK_FRAGMENTS];
shared float s_b[HS_BLOCK_FRAGMENTS];
shared uint s_offset[HS_GROUP_INVOCATIONS + 1];

// What visit() does with a fragment: the walk in progress, a constant at every call.
#define WALK_RANGE 0
#define WALK_FILL 1
#define WALK_MEANS 2
#define WALK_SPREAD 3
#define WALK_HISTOGRAM 4

int g_K;
uint g_count;   // walk 1: the texel's fragments; walk 2: the next free entry of its list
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
    s_depth[g_count] = f.depth;
    s_b[g_count] = f.b;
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

// One sweep over the invocation's own list (`walk` as visit() would take it); counts its
// iterations so that a driver ending the loop early is refused like a cut walk.
void sweep(int walk, uint begin, uint end, bool owner) {
  uint swept = 0u;
  for (uint j = begin; j < end; ++j) {
    ++swept;
    if (walk == WALK_MEANS) add_means(s_depth[j], s_b[j]);
#ifndef HS_FUSED
    else if (walk == WALK_SPREAD) add_spread(s_depth[j], s_b[j]);
#endif
    else add_histogram(s_depth[j], s_b[j]);
  }
  if (owner && swept != end - begin) atomicAdd(pass_status[0], 1u);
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
    atomicMax(pass_status[2], total);
    const uint budget = params.block_fragments != 0u ? min(params.block_fragments, uint(HS_BLOCK_FRAGMENTS))
                                                     : uint(HS_BLOCK_FRAGMENTS);
    if (total > budget) atomicAdd(pass_status[1], 1u);
  }
  barrier();
  const uint begin = s_offset[lane], end = s_offset[lane + 1u];
  const uint total = s_offset[HS_GROUP_INVOCATIONS];
  const uint budget = params.block_fragments != 0u ? min(params.block_fragments, uint(HS_BLOCK_FRAGMENTS))
                                                   : uint(HS_BLOCK_FRAGMENTS);
  const bool kept = total <= budget;  // the same for the whole workgroup: the walks below stay uniform
  if (kept) {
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
    sweep(WALK_MEANS, begin, end, owner);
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
    sweep(WALK_SPREAD, begin, end, owner);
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
    sweep(WALK_HISTOGRAM, begin, end, owner);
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
