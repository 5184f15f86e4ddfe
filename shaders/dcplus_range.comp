// dc-plus pass 1 "depth range": z_min, z_max and the largest b per texel (the occupancy
// threshold), and, for quantile centres, the texel's histogram of b over params.init_slices
// slices of the global depth [0, 1] (cpu/dc_plus_program.cpp, PassId::DcPlusRange).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) writeonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_SUMS) buffer HistogramBuffer { float hist[]; };

float g_z_min, g_z_max, g_b_max;
uint g_hist_at;

void visit(Fragment f) {
  g_z_min = min(g_z_min, f.depth);
  g_z_max = max(g_z_max, f.depth);
  g_b_max = max(g_b_max, f.b);
  const int N = params.init_slices;
  if (N > 0) {
    const uint j = g_hist_at + uint(uniform_bin(0.0, 1.0, N, f.depth));
    hist[j] = hist[j] + f.b;
  }
}

void main() {
  g_z_min = HS_NO_FRAGMENT_DEPTH;
  g_z_max = -1.0;
  g_b_max = 0.0;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  g_hist_at = texel * uint(params.init_slices);
  if (owner)
    for (int j = 0; j < params.init_slices; ++j) hist[g_hist_at + uint(j)] = 0.0;
  rasterize_tile();
  if (!owner) return;
  depth_range[3u * texel] = g_z_min;
  depth_range[3u * texel + 1u] = g_z_max;
  depth_range[3u * texel + 2u] = g_b_max;
}
