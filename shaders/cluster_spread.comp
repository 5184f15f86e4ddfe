// dc pass 3 "cluster spread": each fragment joins the nearest mean; W'_k = sum b and
// S_k = sum b (d - mu_k)^2 over the re-formed clusters.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_SUMS) writeonly buffer SumsBuffer { float sums[]; };
layout(std430, set = 0, binding = HS_BINDING_MEANS) readonly buffer MeansBuffer { float means[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) readonly buffer ClusterCountBuffer {
  uint cluster_count[];
};

int g_n;
float g_mu[HS_MAX_K];
float g_W[HS_MAX_K], g_S[HS_MAX_K];

void visit(Fragment f) { HS_ADD_TO_CLUSTER_SPREAD(g_mu, g_n, f.depth, f.b, g_W, g_S); }

void main() {
  const int K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  g_n = owner ? int(cluster_count[texel]) : 0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    g_mu[k] = owner && k < K ? means[texel * uint(K) + uint(k)] : 0.0;
    g_W[k] = 0.0, g_S[k] = 0.0;
  }
  rasterize_tile();
  if (!owner) return;
  const uint base = texel * uint(2 * K);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k < K) {
      sums[base + uint(k)] = g_W[k];
      sums[base + uint(K + k)] = g_S[k];
    }
  }
}
