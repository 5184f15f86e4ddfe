// dc-plus "lloyd step": each fragment to the nearest current centre, W, sum b r, sum b r^2 about
// it (HS_ADD_TO_CLUSTER_MOMENTS); then means, spreads and weights (texel::lloyd_update). With
// HS_FLAG_DCPLUS_BITS (the last step) fragments with b > 0.25 max b also set their occupancy bit
// (cpu/dc_plus_program.cpp, PassId::DcPlusLloyd).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"
#include "dc_plus_shared.h"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_MEANS) buffer ClustersBuffer { float clusters[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) buffer ClusterCountBuffer { uint cluster_count[]; };

int g_n;
float g_c[HS_MAX_K];
float g_W[HS_MAX_K], g_M[HS_MAX_K], g_Q[HS_MAX_K];
float g_z_min, g_z_max, g_threshold;
uint g_bits[2];

void visit(Fragment f) {
  if (g_n == 0) return;
  HS_ADD_TO_CLUSTER_MOMENTS(g_c, g_n, f.depth, f.b, g_W, g_M, g_Q);
  if ((params.flags & HS_FLAG_DCPLUS_BITS) != 0u && f.b > g_threshold) {
    const int cell = (params.flags & HS_FLAG_DCPLUS_FRONT_CELLS) != 0u ? occupancy_front_cell(g_z_min, g_z_max, f.depth)
                                                                        : occupancy_cell(g_z_min, g_z_max, f.depth);
    g_bits[cell >> 5] |= 1u << uint(cell & 31);
  }
}

void main() {
  const int K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  const uint base = texel * uint(3 * K);
  g_n = owner ? int(cluster_count[3u * texel]) : 0;
  g_z_min = owner ? depth_range[3u * texel] : 0.0;
  g_z_max = owner ? depth_range[3u * texel + 1u] : 0.0;
  g_threshold = owner ? kDcPlusOccupancyRel * depth_range[3u * texel + 2u] : 0.0;
  g_bits[0] = 0u, g_bits[1] = 0u;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    g_c[k] = owner && k < g_n ? clusters[base + uint(k)] : 0.0;
    g_W[k] = 0.0, g_M[k] = 0.0, g_Q[k] = 0.0;
  }
  rasterize_tile();
  if (!owner || g_n == 0) return;
  float mu[HS_MAX_K], sigma[HS_MAX_K], W[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) mu[k] = 0.0, sigma[k] = 0.0, W[k] = 0.0;
  const int n = lloyd_update(g_W, g_M, g_Q, g_c, g_n, mu, sigma, W);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K) {
      clusters[base + uint(k)] = mu[k];
      clusters[base + uint(K + k)] = sigma[k];
      clusters[base + uint(2 * K + k)] = W[k];
    }
  cluster_count[3u * texel] = uint(n);
  if ((params.flags & HS_FLAG_DCPLUS_BITS) != 0u) {
    cluster_count[3u * texel + 1u] = g_bits[0];
    cluster_count[3u * texel + 2u] = g_bits[1];
  }
}
