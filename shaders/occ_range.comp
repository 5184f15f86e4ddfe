// occ pass 1 "depth range": nearest and farthest fragment per texel, and its largest b (the
// occupancy bits' threshold is relative to it).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "tile_raster.glsl"

layout(std430, set = 0, binding = HS_BINDING_DEPTH_RANGE) writeonly buffer DepthRangeBuffer {
  float depth_range[];  // z_min, z_max, largest b per texel
};

float g_z_min, g_z_max, g_b_max;

void visit(Fragment f) {
  g_z_min = min(g_z_min, f.depth);
  g_z_max = max(g_z_max, f.depth);
  g_b_max = max(g_b_max, f.b);
}

void main() {
  g_z_min = HS_NO_FRAGMENT_DEPTH;
  g_z_max = -1.0;
  g_b_max = 0.0;
  rasterize_tile();
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  depth_range[3u * texel] = g_z_min;
  depth_range[3u * texel + 1u] = g_z_max;
  depth_range[3u * texel + 2u] = g_b_max;
}
