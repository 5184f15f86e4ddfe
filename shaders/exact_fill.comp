// exact pass 2 "fill": every fragment's (depth, b) into its texel's CSR slot, in arrival order.
// The owner keeps the cursor in a register: no atomics, and the CPU's order.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_EXACT_OFFSETS) readonly buffer ExactOffsetsBuffer {
  uint exact_offsets[];
};
layout(std430, set = 0, binding = HS_BINDING_EXACT_DEPTH) writeonly buffer ExactDepthBuffer {
  float exact_depth[];
};
layout(std430, set = 0, binding = HS_BINDING_EXACT_T) writeonly buffer ExactTBuffer { float exact_t[]; };

uint g_cursor;

void visit(Fragment f) {
  exact_depth[g_cursor] = f.depth;
  exact_t[g_cursor] = f.b;
  ++g_cursor;
}

void main() {
  g_cursor = owns_texel() ? exact_offsets[owned_texel_index()] : 0u;
  rasterize_tile();
}
