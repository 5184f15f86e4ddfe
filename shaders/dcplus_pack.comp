// dc-plus per-texel step "pack": the texel in the map's format (texel::dcplus_pack; fp32 or q16,
// with or without the occupancy bits), written as words (cpu/dc_plus_program.cpp,
// PassId::DcPlusPack).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"
#include "texel_math.glsl"
#include "dc_plus_shared.h"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_MEANS) readonly buffer ClustersBuffer { float clusters[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) readonly buffer ClusterCountBuffer {
  uint cluster_count[];
};
layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelWordsBuffer { uint texel_words[]; };

void main() {
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  const int K = params.layers;
  const uint format = params.format;
  const uint base = texel * uint(3 * K);
  const bool any = cluster_count[3u * texel] > 0u;
  DcPlusTexel t;
  t.z_min = depth_range[3u * texel];
  t.z_max = depth_range[3u * texel + 1u];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    t.mu[k] = any && k < K ? clusters[base + uint(k)] : 0.0;
    t.sigma[k] = any && k < K ? clusters[base + uint(K + k)] : 0.0;
    t.W[k] = any && k < K ? clusters[base + uint(2 * K + k)] : 0.0;
  }
  t.bits_lo = cluster_count[3u * texel + 1u];
  t.bits_hi = cluster_count[3u * texel + 2u];
  uint words[3 * HS_MAX_K + 4];
  [[unroll]] for (int i = 0; i < 3 * HS_MAX_K + 4; ++i) words[i] = 0u;
  dcplus_pack(t, K, format, words);
  const int stride = HS_DCPLUS_STRIDE(K, format);
  const uint at = texel * uint(stride);
  [[unroll]] for (int i = 0; i < 3 * HS_MAX_K + 4; ++i)
    if (i < stride) texel_words[at + uint(i)] = words[i];
}
