// dc per-texel step "means": mu_k = M_k / W_k over the non-empty clusters (texel::cluster_means).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"
#include "texel_math.glsl"

layout(std430, set = 0, binding = HS_BINDING_SUMS) readonly buffer SumsBuffer { float sums[]; };
layout(std430, set = 0, binding = HS_BINDING_MEANS) writeonly buffer MeansBuffer { float means[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) writeonly buffer ClusterCountBuffer {
  uint cluster_count[];
};

void main() {
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  const int K = params.layers;
  const uint base = texel * uint(2 * K);
  float W[HS_MAX_K], M[HS_MAX_K], mu[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    mu[k] = 0.0;  // the entries past the non-empty clusters, as the CPU's zeroed means
    W[k] = k < K ? sums[base + uint(k)] : 0.0;
    M[k] = k < K ? sums[base + uint(K + k)] : 0.0;
  }
  const int n = cluster_means(W, M, K, mu);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K) means[texel * uint(K) + uint(k)] = mu[k];
  cluster_count[texel] = uint(n);
}
