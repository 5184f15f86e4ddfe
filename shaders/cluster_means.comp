// dc pass 2 "cluster means" (W_k = sum b, M_k = sum b d) and, with HS_FUSED, dc-fused's
// "cluster means+spread" (W_k, M'_k = sum b (d - c_k), Q_k = sum b (d - c_k)^2): one k-means step
// from the uniform initial centres. Sums live in registers; the owner writes them once.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_SUMS) writeonly buffer SumsBuffer { float sums[]; };

int g_K;
float g_c[HS_MAX_K];
float g_W[HS_MAX_K], g_M[HS_MAX_K];
#ifdef HS_FUSED
float g_Q[HS_MAX_K];
#endif

void visit(Fragment f) {
#ifdef HS_FUSED
  HS_ADD_TO_CLUSTER_MOMENTS(g_c, g_K, f.depth, f.b, g_W, g_M, g_Q);
#else
  HS_ADD_TO_CLUSTER_MEANS(g_c, g_K, f.depth, f.b, g_W, g_M);
#endif
}

void main() {
  g_K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  const float z_min = owner ? depth_range[2u * texel] : 0.0;
  const float z_max = owner ? depth_range[2u * texel + 1u] : 0.0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    g_c[k] = initial_centre(k, g_K, z_min, z_max, params.init_scale);
    g_W[k] = 0.0, g_M[k] = 0.0;
#ifdef HS_FUSED
    g_Q[k] = 0.0;
#endif
  }
  rasterize_tile();
  if (!owner) return;
#ifdef HS_FUSED
  const uint base = texel * uint(3 * g_K);
#else
  const uint base = texel * uint(2 * g_K);
#endif
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k < g_K) {
      sums[base + uint(k)] = g_W[k];
      sums[base + uint(g_K + k)] = g_M[k];
#ifdef HS_FUSED
      sums[base + uint(2 * g_K + k)] = g_Q[k];
#endif
    }
  }
}
