// exact pass 1 "count": fragments per texel. The host turns the counts into CSR offsets (it
// needs the total to size the fragment buffers anyway) and uploads them for "fill".
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_EXACT_OFFSETS) writeonly buffer ExactOffsetsBuffer {
  uint exact_offsets[];
};

uint g_count;

void visit(Fragment f) { ++g_count; }

void main() {
  g_count = 0u;
  rasterize_tile();
  if (owns_texel()) exact_offsets[owned_texel_index()] = g_count;
}
