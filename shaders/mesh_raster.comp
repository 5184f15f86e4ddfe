// Mesh pass "mesh raster": cpu/triangle_raster.cpp's per-pixel test, one 16x16 workgroup per tile
// and one invocation per pixel. The workgroup stages the tile's screen triangles (binned like
// segments, ascending: the CPU's order) in shared memory; each invocation runs the edge functions
// of triangle_raster_shared.h at its pixel centre and keeps the nearest surface, ties to the
// earlier triangle. Writes the
// visibility buffer (camera) or, under HS_FLAG_MESH_LIGHT, a light's opaque depth.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"
#include "triangle_raster_shared.h"

layout(std430, set = 0, binding = HS_BINDING_TILE_OFFSETS) readonly buffer TileOffsetsBuffer { uint tile_offsets[]; };
layout(std430, set = 0, binding = HS_BINDING_TILE_SEGMENTS) readonly buffer TileListsBuffer { uint tile_lists[]; };
layout(std430, set = 0, binding = HS_BINDING_SCREEN_TRIANGLES) readonly buffer ScreenTrianglesBuffer {
  GpuScreenTriangle screen_triangles[];
};
layout(std430, set = 0, binding = HS_BINDING_PROJECTION) readonly buffer ProjectionBuffer { GpuProjection projection; };
layout(std430, set = 0, binding = HS_BINDING_SURFACE) writeonly buffer SurfaceBuffer { GpuSurface surface[]; };
layout(std430, set = 0, binding = HS_BINDING_OPAQUE_DEPTH) writeonly buffer OpaqueDepthBuffer { float opaque_depth[]; };
layout(std430, set = 0, binding = HS_BINDING_STATUS) buffer StatusBuffer { uint pass_status[]; };

const uint kBatch = 64u;  // 5.5 KiB of shared memory
shared GpuScreenTriangle s_tris[kBatch];

void main() {
  const uint tile = gl_WorkGroupID.y * uint(params.tiles_x) + gl_WorkGroupID.x;
  const bool owner = owns_texel();
  const ivec2 p = owned_texel();
  const uint lane = gl_LocalInvocationIndex;
  const uint begin = tile_offsets[tile], end = tile_offsets[tile + 1u];
  const int W = params.width;
  precise float cx = float(p.x) + 0.5, cy = float(p.y) + 0.5;
  float best = 2.0;  // SurfaceSample's "none"
  uint best_tri = HS_NO_TRIANGLE;
  uint visited = 0u;  // triangles walked: fewer than the tile's if the driver ended the loop early
  float best_b1 = 0.0, best_b2 = 0.0;
  for (uint base = begin; base < end; base += kBatch) {
    if (lane < kBatch && base + lane < end) s_tris[lane] = screen_triangles[tile_lists[base + lane]];
    barrier();
    const uint n = min(kBatch, end - base);
    if (owner)
      for (uint j = 0u; j < n; ++j) {
        ++visited;
        const GpuScreenTriangle st = s_tris[j];
        float inv_area;
        if (!triangle_inv_area(st, inv_area)) continue;
        int x0, y0, x1, y1;
        if (!triangle_pixels(st, W, params.height, x0, y0, x1, y1) || p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1)
          continue;
        vec3 w;
        if (!triangle_weights(st, inv_area, cx, cy, w)) continue;
        float q;
        const float depth = triangle_depth(st, w, q);
        if (!(depth < best)) continue;  // ties keep the earlier (lower-index) triangle
        best = depth;
        best_tri = st.triangle;
        const vec2 b = triangle_barycentrics(st, w, q);
        best_b1 = b.x, best_b2 = b.y;
      }
    barrier();
  }
  if (!owner) return;
  if (visited != end - begin) atomicAdd(pass_status[0], 1u);  // the host refuses the result
  const uint pixel = owned_texel_index();
  if ((params.flags & HS_FLAG_MESH_LIGHT) != 0u) {
    opaque_depth[pixel] = best_tri == HS_NO_TRIANGLE ? HS_NO_OCCLUDER_DEPTH : best + projection.mesh_bias;
  } else {
    surface[pixel] = GpuSurface(best_tri, best, best_b1, best_b2);
    opaque_depth[pixel] = best_tri == HS_NO_TRIANGLE || best > 1.0 ? HS_NO_OCCLUDER_DEPTH : best;
  }
}
