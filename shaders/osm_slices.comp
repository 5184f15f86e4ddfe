// osm pass "slices": N slices uniform over [0, 1] (the casters' global depth range), all in one
// pass. The owner accumulates in the map itself (N goes up to 256).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) buffer TexelsBuffer { float texels[]; };

uint g_base;

void visit(Fragment f) {
  const uint j = uint(uniform_bin(0.0, 1.0, params.layers, f.depth));
  texels[g_base + uint(HS_OSM_WEIGHT_AT) + j] += f.b;
}

void main() {
  const bool owner = owns_texel();
  g_base = owner ? owned_texel_index() * uint(HS_OSM_STRIDE(params.layers)) : 0u;
  if (owner)
    for (int j = 0; j < params.layers; ++j) texels[g_base + uint(HS_OSM_WEIGHT_AT + j)] = 0.0;
  rasterize_tile();
}
