// uniform pass 2 "histogram": N equal bins between the texel's z_min and z_max. N goes up to
// 256, so the owner accumulates in the map itself (its own texel: no other invocation writes it),
// then stores (z_min, z_max) in front of the bins.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_TEXELS) buffer TexelsBuffer { float texels[]; };

float g_z_min, g_z_max;
uint g_base;

void visit(Fragment f) {
  const uint j = uint(uniform_bin(g_z_min, g_z_max, params.layers, f.depth));
  texels[g_base + uint(HS_UNIFORM_WEIGHT_AT) + j] += f.b;
}

void main() {
  const int N = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  g_base = texel * uint(HS_UNIFORM_STRIDE(N));
  g_z_min = owner ? depth_range[2u * texel] : 0.0;
  g_z_max = owner ? depth_range[2u * texel + 1u] : 0.0;
  if (owner)
    for (int j = 0; j < N; ++j) texels[g_base + uint(HS_UNIFORM_WEIGHT_AT + j)] = 0.0;
  rasterize_tile();
  if (!owner) return;
  texels[g_base + uint(HS_UNIFORM_Z_MIN_AT)] = g_z_min;
  texels[g_base + uint(HS_UNIFORM_Z_MAX_AT)] = g_z_max;
}
