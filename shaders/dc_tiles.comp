// dc's (and, with HS_FUSED, dc-fused's) whole plan as one tile program: one 8x8 workgroup per
// block of a 16x16 tile, which rasterizes the tile's segments for its 64 texels once into
// per-texel fragment lists and then runs every pass as a sweep over them (the lists, the spill
// buffer and the re-walk fallback: tile_program_lists.glsl).
//
//   walk 1: depth range and each texel's fragment count (the "depth range" pass);
//   then walk 2 fills the lists, and the cluster means, means, cluster spread, bins and histogram
//   run over them. Each texel sees its fragments in the CPU's order, and the per-texel steps are
//   the passes' own (texel_math_shared.h), so the map equals the pass-per-dispatch path's to the
//   bit.
//
// The depth range, sums, means and counts stay in registers: only the map (and the spilled
// lists) is written.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "raster_shared.h"
#define HS_WALK_KINDS
#define HS_GROUP_SIDE HS_BLOCK_SIDE
#define HS_RASTER_BATCH HS_BLOCK_BATCH
#include "tile_raster.glsl"
#include "tile_program_lists.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelsBuffer { float texels[]; };

// The passes after walk 2, as add_fragment() takes them.
#define WALK_MEANS 2
#define WALK_SPREAD 3
#define WALK_HISTOGRAM 4

int g_K;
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

// tile_program_lists.glsl's steps: walk 1's ("depth range", depth_range.comp), then the passes'.
void add_range(float d, float b) {
  g_z_min = min(g_z_min, d);
  g_z_max = max(g_z_max, d);
}
void add_fragment(int walk, float d, float b) {
  if (walk == WALK_MEANS) add_means(d, b);
#ifndef HS_FUSED
  else if (walk == WALK_SPREAD) add_spread(d, b);
#endif
  else add_histogram(d, b);
}

void main() {
  if (block_past_raster()) return;
  g_K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;

  // "depth range" (depth_range.comp), counting each texel's fragments; then the lists.
  g_z_min = HS_NO_FRAGMENT_DEPTH;
  g_z_max = -1.0;
  const BlockLists lists = build_lists();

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
  sweep_lists(WALK_MEANS, lists);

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
  sweep_lists(WALK_SPREAD, lists);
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
  sweep_lists(WALK_HISTOGRAM, lists);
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
