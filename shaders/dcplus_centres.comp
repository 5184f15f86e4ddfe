// dc-plus per-texel step "centres": the initial centres, uniform cells or the weight quantiles of
// pass 1's histogram (texel::quantile_centres), into the clusters' means; n = K where the texel
// has fragments (cpu/dc_plus_program.cpp, PassId::DcPlusCentres).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"
#include "texel_math.glsl"
#include "dc_plus_shared.h"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_SUMS) readonly buffer HistogramBuffer { float hist[]; };
layout(std430, set = 0, binding = HS_BINDING_MEANS) writeonly buffer ClustersBuffer { float clusters[]; };
layout(std430, set = 0, binding = HS_BINDING_CLUSTER_COUNT) writeonly buffer ClusterCountBuffer {
  uint cluster_count[];
};

void main() {
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  const int K = params.layers, N = params.init_slices;
  const float z_min = depth_range[3u * texel], z_max = depth_range[3u * texel + 1u];
  const bool any = z_max >= z_min;
  float c[HS_MAX_K];
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) c[k] = 0.0;
  if (any) {
    if (N > 0) {
      float h[kDcPlusMaxSlices];
      for (int j = 0; j < kDcPlusMaxSlices; ++j) h[j] = j < N ? hist[texel * uint(N) + uint(j)] : 0.0;
      quantile_centres(h, N, z_min, z_max, K, c);
    } else {
      [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
        if (k < K) c[k] = initial_centre(k, K, z_min, z_max, 1.0);
    }
  }
  const uint base = texel * uint(3 * K);
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K) {
      clusters[base + uint(k)] = c[k];
      clusters[base + uint(K + k)] = 0.0;
      clusters[base + uint(2 * K + k)] = 0.0;
    }
  cluster_count[3u * texel] = any ? uint(K) : 0u;
  cluster_count[3u * texel + 1u] = 0u;
  cluster_count[3u * texel + 2u] = 0u;
}
