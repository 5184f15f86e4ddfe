// occ pass 2 "occupancy": each fragment's b into the slab of its bit, and its bit set when its b
// exceeds occ_threshold x the texel's largest b (texel_math_shared.h). The owner accumulates in
// the map itself (its own texel: no other invocation writes it); the bits are uints in float
// slots, as the CPU stores them.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) readonly buffer DepthRangeBuffer {
  float depth_range[];
};
layout(std430, set = 0, binding = HS_BINDING_TEXELS) buffer TexelsBuffer { float texels[]; };

float g_z_min, g_z_max, g_b_max;
uint g_base;

void visit(Fragment f) {
  const int bit = uniform_bin(g_z_min, g_z_max, params.occ_bits, f.depth);
  const uint slab = uint(occ_slab_of_bit(bit, params.occ_bits, params.layers));
  texels[g_base + uint(HS_OCC_SLAB_AT) + slab] += f.b;
  if (occ_sets_bit(f.b, params.occ_threshold, g_b_max)) {
    const uint at = g_base + uint(HS_OCC_BITS_AT(params.layers)) + uint(bit / 32);
    texels[at] = uintBitsToFloat(floatBitsToUint(texels[at]) | (1u << uint(bit % 32)));
  }
}

void main() {
  const int M = params.layers;
  const bool owner = owns_texel();
  const uint texel = owner ? owned_texel_index() : 0u;
  g_base = texel * uint(HS_OCC_STRIDE(M, params.occ_bits));
  g_z_min = owner ? depth_range[3u * texel] : 0.0;
  g_z_max = owner ? depth_range[3u * texel + 1u] : 0.0;
  g_b_max = owner ? depth_range[3u * texel + 2u] : 0.0;
  if (owner)
    for (int j = 0; j < HS_OCC_STRIDE(M, params.occ_bits); ++j) texels[g_base + uint(j)] = 0.0;
  rasterize_tile();
  if (!owner) return;
  texels[g_base + uint(HS_OCC_Z_MIN_AT)] = g_z_min;
  texels[g_base + uint(HS_OCC_Z_MAX_AT)] = g_z_max;
}
