// dc per-texel step "bins" (pass 4): sigma_k from the spread sums, then texel::cluster_bins into
// the map's L[K], R[K] (B[K] zeroed for the histogram). With HS_FUSED (dc-fused): means and
// sigma from the moments about the initial centres, and the means are written for the histogram.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"
#include "texel_math.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_SUMS) readonly buffer SumsBuffer { float sums[]; };
#ifdef HS_FUSED
layout(std430, set = 0, binding = HS_BINDING_MEANS) writeonly buffer MeansBuffer { float means[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) writeonly buffer ClusterCountBuffer {
  uint cluster_count[];
};
#else
layout(std430, set = 0, binding = HS_BINDING_MEANS) readonly buffer MeansBuffer { float means[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) readonly buffer ClusterCountBuffer {
  uint cluster_count[];
};
#endif
layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelsBuffer { float texels[]; };

void main() {
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  const int K = params.layers;
  const float z_min = depth_range[2u * texel], z_max = depth_range[2u * texel + 1u];
  float mu[HS_MAX_K], sigma[HS_MAX_K], L[HS_MAX_K], R[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) mu[k] = 0.0, sigma[k] = 0.0, L[k] = 0.0, R[k] = 0.0;
  int n = 0;
  float W[HS_MAX_K], S[HS_MAX_K];  // fused: M' in S
#ifdef HS_FUSED
  const uint base = texel * uint(3 * K);
  float Q[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    W[k] = k < K ? sums[base + uint(k)] : 0.0;
    S[k] = k < K ? sums[base + uint(K + k)] : 0.0;
    Q[k] = k < K ? sums[base + uint(2 * K + k)] : 0.0;
  }
  n = clusters_from_moments(W, S, Q, K, z_min, z_max, params.init_scale, mu, sigma);
  if (n > 0) cluster_bins(mu, sigma, n, z_min, z_max, L, R);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K) means[texel * uint(K) + uint(k)] = mu[k];
  cluster_count[texel] = uint(n);
#else
  const uint base = texel * uint(2 * K);
  n = int(cluster_count[texel]);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    mu[k] = k < K ? means[texel * uint(K) + uint(k)] : 0.0;
    W[k] = k < K ? sums[base + uint(k)] : 0.0;
    S[k] = k < K ? sums[base + uint(K + k)] : 0.0;
  }
  cluster_spreads(W, S, n, sigma);
  if (n > 0) cluster_bins(mu, sigma, n, z_min, z_max, L, R);
#endif
  const uint t = texel * uint(HS_BINS_STRIDE(K));
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k < K) {
      texels[t + uint(HS_BINS_LEFT_AT(K) + k)] = L[k];
      texels[t + uint(HS_BINS_RIGHT_AT(K) + k)] = R[k];
      texels[t + uint(HS_BINS_WEIGHT_AT(K) + k)] = 0.0;
    }
  }
}
