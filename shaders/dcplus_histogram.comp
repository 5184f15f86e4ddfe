// dc-plus with the ramp reconstruction, "histogram": bins from the means and spreads
// (texel::cluster_bins), each fragment's b into its bin (texel::histogram_bin); the totals replace
// the weights (cpu/dc_plus_program.cpp, PassId::DcPlusHistogram).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_MEANS) buffer ClustersBuffer { float clusters[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) readonly buffer ClusterCountBuffer {
  uint cluster_count[];
};

int g_n;
float g_L[HS_MAX_K], g_R[HS_MAX_K], g_mu[HS_MAX_K], g_B[HS_MAX_K];

void visit(Fragment f) {
  if (g_n == 0) return;
  const int k = histogram_bin(g_L, g_R, g_mu, g_n, f.depth);
  g_B[k] += f.b;
}

void main() {
  const int K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  const uint base = texel * uint(3 * K);
  g_n = owner ? int(cluster_count[3u * texel]) : 0;
  float sigma[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    g_mu[k] = owner && k < K ? clusters[base + uint(k)] : 0.0;
    sigma[k] = owner && k < K ? clusters[base + uint(K + k)] : 0.0;
    g_L[k] = 0.0, g_R[k] = 0.0, g_B[k] = 0.0;
  }
  if (g_n > 0) cluster_bins(g_mu, sigma, g_n, depth_range[3u * texel], depth_range[3u * texel + 1u], g_L, g_R);
  rasterize_tile();
  if (!owner || g_n == 0) return;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < g_n) clusters[base + uint(2 * K + k)] = g_B[k];
}
