// depth pass "depth": a plain depth map of the strands' 1-texel cores (2 where none).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer TexelsBuffer { float texels[]; };

float g_z;

void visit(Fragment f) {
  if (f.core) g_z = min(g_z, f.depth);
}

void main() {
  g_z = HS_NO_FRAGMENT_DEPTH;
  rasterize_tile();
  if (owns_texel()) texels[owned_texel_index() * uint(HS_DEPTH_STRIDE) + uint(HS_DEPTH_Z_AT)] = g_z;
}
