// Mesh pass "mesh raster": triangle_raster.cpp's per-pixel loop, one 16x16 workgroup per tile and
// one invocation per pixel. The workgroup stages the tile's screen triangles (binned like segments,
// ascending: the CPU's order) in shared memory; each invocation runs the CPU's edge functions at
// its pixel centre and keeps the nearest surface, ties to the earlier triangle. Writes the
// visibility buffer (camera) or, under HS_FLAG_MESH_LIGHT, a light's opaque depth.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"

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
        precise float area = (st.x1 - st.x0) * (st.y2 - st.y0) - (st.x2 - st.x0) * (st.y1 - st.y0);
        if (abs(area) < 1e-12) continue;
        precise float inv_area = 1.0 / area;
        // Clamped in float first: int() of a huge float is undefined (as in C++).
        const int py0 = int(max(ceil(st.min_y - 0.5), -1.0));
        const int py1 = int(min(floor(st.max_y - 0.5), float(params.height)));
        precise float fx0 = max(0.0, min(st.x0, min(st.x1, st.x2)) - 0.5);
        precise float fx1 = min(float(W - 1), max(st.x0, max(st.x1, st.x2)) - 0.5);
        if (fx0 > fx1 || p.y < py0 || p.y > py1 || p.x < int(ceil(fx0)) || p.x > int(floor(fx1))) continue;
        // Screen-space barycentrics from edge functions (either winding).
        precise float w0 = ((st.x1 - cx) * (st.y2 - cy) - (st.x2 - cx) * (st.y1 - cy)) * inv_area;
        precise float w1 = ((st.x2 - cx) * (st.y0 - cy) - (st.x0 - cx) * (st.y2 - cy)) * inv_area;
        precise float w2 = 1.0 - w0 - w1;
        if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) continue;
        precise float q = w0 * st.q0 + w1 * st.q1 + w2 * st.q2;
        precise float depth = (w0 * st.dq0 + w1 * st.dq1 + w2 * st.dq2) / q;
        if (!(depth < best)) continue;  // ties keep the earlier (lower-index) triangle
        best = depth;
        best_tri = st.triangle;
        precise float b1 = (w0 * st.b1q0 + w1 * st.b1q1 + w2 * st.b1q2) / q;
        precise float b2 = (w0 * st.b2q0 + w1 * st.b2q1 + w2 * st.b2q2) / q;
        best_b1 = b1, best_b2 = b2;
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
