// What the setup passes share (bin_project, bin_tiles, bin_offsets, bin_sort): the projection of
// this build and the tile lists they write. The passes replace the host's projection and binning
// (hs::cpu::SegmentRaster's constructor) step for step: project every point, count each
// segment's tiles, prefix-sum the counts into CSR offsets, fill the lists, sort each list by
// segment index. The sort makes the lists exactly the CPU's (the fill's atomics leave them in
// any order), so every later pass sums each texel's fragments in the CPU's order.
#ifndef HS_BIN_COMMON_GLSL
#define HS_BIN_COMMON_GLSL

#include "raster_shared.h"
#include "segment_raster_shared.h"  // segment_tile_range

layout(push_constant) uniform PassParamsBlock { PassParams params; };

layout(std430, set = 0, binding = HS_BINDING_PROJECTION) readonly buffer ProjectionBuffer {
  GpuProjection projection;
};

// The build's world -> view matrix (GpuProjection::view, column-major as glm's).
mat4 projection_view() {
  const float m[16] = projection.view;
  return mat4(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15]);
}

// The invocation's item in a 1D dispatch spread over x and y (GpuPassRunner::dispatch).
uint dispatch_index() { return (gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x) * 256u + gl_LocalInvocationID.x; }

#endif  // HS_BIN_COMMON_GLSL
