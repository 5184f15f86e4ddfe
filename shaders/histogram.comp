// dc and dc-fused pass 5 "histogram": each fragment's b goes to the first bin containing its
// depth, else to the nearest cluster's bin (texel::histogram_bin); B_k into the map.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_MEANS) readonly buffer MeansBuffer { float means[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) readonly buffer ClusterCountBuffer {
  uint cluster_count[];
};
layout(std430, set = 0, binding = HS_BINDING_TEXELS) buffer TexelsBuffer { float texels[]; };

int g_n;
float g_L[HS_MAX_K], g_R[HS_MAX_K], g_mu[HS_MAX_K], g_B[HS_MAX_K];

void visit(Fragment f) {
  const int k = histogram_bin(g_L, g_R, g_mu, g_n, f.depth);
  g_B[k] += f.b;
}

void main() {
  const int K = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  const uint t = texel * uint(HS_BINS_STRIDE(K));
  g_n = owner ? int(cluster_count[texel]) : 0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    const bool used = owner && k < K;
    g_L[k] = used ? texels[t + uint(HS_BINS_LEFT_AT(K) + k)] : 0.0;
    g_R[k] = used ? texels[t + uint(HS_BINS_RIGHT_AT(K) + k)] : 0.0;
    g_mu[k] = used ? means[texel * uint(K) + uint(k)] : 0.0;
    g_B[k] = 0.0;
  }
  rasterize_tile();
  if (!owner) return;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K) texels[t + uint(HS_BINS_WEIGHT_AT(K) + k)] = g_B[k];
}
