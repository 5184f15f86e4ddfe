// dom pass 1 "front depth": the texel's nearest fragment z0 (2 where none); layer sums zeroed.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelsBuffer { float texels[]; };

float g_z0;

void visit(Fragment f) { g_z0 = min(g_z0, f.depth); }

void main() {
  g_z0 = HS_NO_FRAGMENT_DEPTH;
  rasterize_tile();
  if (!owns_texel()) return;
  const uint t = owned_texel_index() * uint(HS_DOM_STRIDE(params.layers));
  texels[t + uint(HS_DOM_FRONT_AT)] = g_z0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < params.layers) texels[t + uint(HS_DOM_WEIGHT_AT + k)] = 0.0;
}
