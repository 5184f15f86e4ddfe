// What every light-view pass shares: the 16x16 workgroup over one tile, the push constants, and
// the texel each invocation owns. Geometry passes (tile_raster.glsl) and per-texel passes (bins,
// means, sort) use the same grid, so a dispatch is always (tiles_x, tiles_y, 1) workgroups.
#ifndef HS_PASS_COMMON_GLSL
#define HS_PASS_COMMON_GLSL

#include "raster_shared.h"
#include "texel_layout_shared.h"

// A workgroup is one tile, or (tile programs, HS_GROUP_SIDE 8) one block of a tile: the
// includer defines HS_GROUP_SIDE before this file to use blocks.
#ifndef HS_GROUP_SIDE
#define HS_GROUP_SIDE HS_TILE_SIZE
#endif
#define HS_GROUP_INVOCATIONS (HS_GROUP_SIDE * HS_GROUP_SIDE)
#define HS_GROUPS_PER_TILE_SIDE (HS_TILE_SIZE / HS_GROUP_SIDE)

layout(local_size_x = HS_GROUP_SIDE, local_size_y = HS_GROUP_SIDE, local_size_z = 1) in;

layout(push_constant) uniform PassParamsBlock { PassParams params; };

// The texel this invocation owns, and whether it lies on the raster (edge tiles are partial).
ivec2 owned_texel() { return ivec2(gl_WorkGroupID.xy) * HS_GROUP_SIDE + ivec2(gl_LocalInvocationID.xy); }
bool owns_texel() {
  const ivec2 p = owned_texel();
  return p.x < params.width && p.y < params.height;
}
uint owned_texel_index() {
  const ivec2 p = owned_texel();
  return uint(p.y) * uint(params.width) + uint(p.x);
}

#endif  // HS_PASS_COMMON_GLSL
