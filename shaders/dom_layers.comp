// dom pass 2 "layers": K layers measured from z0 (texel::dom_layer with the host's layer ends).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) buffer TexelsBuffer { float texels[]; };

float g_z0;
float g_B[HS_MAX_K];
float g_layer_end[HS_MAX_K];

void visit(Fragment f) {
  const int k = dom_layer(g_z0, f.depth, params.layers, g_layer_end);
  g_B[k] += f.b;
}

void main() {
  const bool owner = owns_texel();
  const uint t = owner ? owned_texel_index() * uint(HS_DOM_STRIDE(params.layers)) : 0u;
  g_z0 = owner ? texels[t + uint(HS_DOM_FRONT_AT)] : HS_NO_FRAGMENT_DEPTH;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) g_B[k] = 0.0, g_layer_end[k] = params.dom_layer_end[k];
  rasterize_tile();
  if (!owner) return;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < params.layers) texels[t + uint(HS_DOM_WEIGHT_AT + k)] = g_B[k];
}
