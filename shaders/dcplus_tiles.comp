// dc-plus's whole plan as one tile program, as dc_tiles.comp runs dc's: one 8x8 workgroup per
// block of a 16x16 tile rasterizes the tile's segments for its 64 texels once into per-texel
// fragment lists (in shared memory, in a region of the spill buffer, or, where neither has room,
// re-walking the segments per pass: tile_program_lists.glsl, dc_tiles.comp's lists, counters and
// budgets), and every pass of the plan runs as a sweep over them:
//
//   walk 1: "depth range" (dcplus_range.comp): z_min, z_max, the largest b and, for quantile
//   centres, the texel's histogram of b over params.init_slices slices, counting the fragments;
//   walk 2 fills the lists; "centres" (dcplus_centres.comp); params.lloyd_steps sweeps of
//   "lloyd step" (dcplus_lloyd.comp), the last one setting the occupancy bits; with the ramp
//   reconstruction a "histogram" sweep (dcplus_histogram.comp); then "pack" (dcplus_pack.comp).
//
// Each texel sees its fragments in the CPU's order and each step is the pass's own
// (dc_plus_shared.h), with the pass-per-dispatch path's values between passes (its buffers hold
// the first K entries; a pass skips a texel with no cluster), so the map equals that path's to the
// bit. The histogram (up to kDcPlusMaxSlices floats) is a private array, live only from walk 1 to
// the centres: no shared memory. Only the map (and the spilled lists) is written.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "raster_shared.h"
#define HS_WALK_KINDS
#define HS_GROUP_SIDE HS_BLOCK_SIDE
#define HS_RASTER_BATCH HS_BLOCK_BATCH
#include "tile_raster.glsl"
#include "dc_plus_shared.h"
#include "tile_program_lists.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelWordsBuffer { uint texel_words[]; };

// The passes after walk 2, as add_fragment() takes them.
#define WALK_LLOYD 2
#define WALK_HISTOGRAM 3

float g_z_min, g_z_max, g_b_max;
float g_hist[kDcPlusMaxSlices];  // walk 1, quantile centres: b per slice of the global depth
int g_n;  // the clusters a Lloyd step assigns to (0: the texel has none, and every step skips it)
float g_c[HS_MAX_K], g_W[HS_MAX_K], g_M[HS_MAX_K], g_Q[HS_MAX_K];  // a Lloyd step's centres and moments
bool g_set_bits;  // the last Lloyd step: fragments over g_threshold set their occupancy cell's bit
bool g_front_cells;
float g_threshold;
uint g_bits[2];
float g_mu[HS_MAX_K], g_L[HS_MAX_K], g_R[HS_MAX_K], g_B[HS_MAX_K];  // the histogram's bins

// tile_program_lists.glsl's steps: walk 1's ("depth range", dcplus_range.comp), then the passes'.
void add_range(float d, float b) {
  g_z_min = min(g_z_min, d);
  g_z_max = max(g_z_max, d);
  g_b_max = max(g_b_max, b);
  const int N = params.init_slices;
  if (N > 0) {
    const int j = uniform_bin(0.0, 1.0, N, d);
    g_hist[j] = g_hist[j] + b;
  }
}
void add_lloyd(float d, float b) {
  if (g_n == 0) return;
  HS_ADD_TO_CLUSTER_MOMENTS(g_c, g_n, d, b, g_W, g_M, g_Q);
  if (g_set_bits && b > g_threshold) {
    const int cell = g_front_cells ? occupancy_front_cell(g_z_min, g_z_max, d) : occupancy_cell(g_z_min, g_z_max, d);
    g_bits[cell >> 5] |= 1u << uint(cell & 31);
  }
}
void add_histogram(float d, float b) {
  if (g_n == 0) return;
  const int k = histogram_bin(g_L, g_R, g_mu, g_n, d);
  g_B[k] += b;
}

void add_fragment(int walk, float d, float b) {
  if (walk == WALK_LLOYD) add_lloyd(d, b);
  else add_histogram(d, b);
}

void main() {
  if (block_past_raster()) return;
  const int K = params.layers;
  const uint format = params.format;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;

  // "depth range" (dcplus_range.comp), counting each texel's fragments; then the lists.
  g_z_min = HS_NO_FRAGMENT_DEPTH;
  g_z_max = -1.0;
  g_b_max = 0.0;
  for (int j = 0; j < kDcPlusMaxSlices; ++j) g_hist[j] = 0.0;
  const BlockLists lists = build_lists();

  // "centres" (dcplus_centres.comp): n = K where the texel has fragments.
  const bool any = g_z_max >= g_z_min;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) g_c[k] = 0.0;
  if (any) {
    if (params.init_slices > 0) {
      quantile_centres(g_hist, params.init_slices, g_z_min, g_z_max, K, g_c);
    } else {
      [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
        if (k < K) g_c[k] = initial_centre(k, K, g_z_min, g_z_max, 1.0);
    }
  }
  g_n = any ? K : 0;

  // "lloyd step" (dcplus_lloyd.comp) params.lloyd_steps times; the last sets the occupancy bits
  // (only read where the format keeps them).
  float mu[HS_MAX_K], sigma[HS_MAX_K], W[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) mu[k] = 0.0, sigma[k] = 0.0, W[k] = 0.0;
  g_bits[0] = 0u, g_bits[1] = 0u;
  g_threshold = kDcPlusOccupancyRel * g_b_max;
  g_front_cells = (format & HS_DCPLUS_FRONT_CELLS) != 0u;
  const int steps = params.lloyd_steps;
  for (int step = 1; step <= steps; ++step) {
    g_set_bits = step == steps && (format & HS_DCPLUS_OCCUPANCY) != 0u;
    [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) g_W[k] = 0.0, g_M[k] = 0.0, g_Q[k] = 0.0;
    sweep_lists(WALK_LLOYD, lists);
    if (g_n > 0) {
      [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) mu[k] = 0.0, sigma[k] = 0.0, W[k] = 0.0;
      g_n = lloyd_update(g_W, g_M, g_Q, g_c, g_n, mu, sigma, W);
      // The next step's centres: the means (the dropped clusters' slots hold 0, as in the buffer).
      [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) g_c[k] = mu[k];
    }
  }

  // "histogram" (dcplus_histogram.comp), with the ramp reconstruction: the bins' totals replace
  // the weights.
  if ((format & HS_DCPLUS_RAMP) != 0u) {
    [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
      g_mu[k] = k < K ? mu[k] : 0.0;
      g_L[k] = 0.0, g_R[k] = 0.0, g_B[k] = 0.0;
    }
    {
      float s[HS_MAX_K];
      [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) s[k] = k < K ? sigma[k] : 0.0;
      if (g_n > 0) cluster_bins(g_mu, s, g_n, g_z_min, g_z_max, g_L, g_R);
    }
    sweep_lists(WALK_HISTOGRAM, lists);
    [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
      if (k < g_n) W[k] = g_B[k];
  }

  // "pack" (dcplus_pack.comp).
  if (!owner) return;
  const bool clustered = g_n > 0;
  DcPlusTexel t;
  t.z_min = g_z_min;
  t.z_max = g_z_max;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    t.mu[k] = clustered && k < K ? mu[k] : 0.0;
    t.sigma[k] = clustered && k < K ? sigma[k] : 0.0;
    t.W[k] = clustered && k < K ? W[k] : 0.0;
  }
  // The bits as the last step left them, clusters or not (that pass writes them wherever it ran).
  t.bits_lo = g_bits[0];
  t.bits_hi = g_bits[1];
  uint words[3 * HS_MAX_K + 4];
  [[unroll]] for (int i = 0; i < 3 * HS_MAX_K + 4; ++i) words[i] = 0u;
  dcplus_pack(t, K, format, words);
  const int stride = HS_DCPLUS_STRIDE(K, format);
  const uint at = texel * uint(stride);
  [[unroll]] for (int i = 0; i < 3 * HS_MAX_K + 4; ++i)
    if (i < stride) texel_words[at + uint(i)] = words[i];
}
