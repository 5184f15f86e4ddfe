// Mesh pass "mesh setup", one invocation per triangle: cpu/triangle_raster.cpp's view transform,
// near-plane clipping (z >= clip_start: up to a quad) and projection, by the functions of
// triangle_raster_shared.h, into up to two screen triangles at 2t and 2t + 1 (the CPU's order).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"
#include "triangle_raster_shared.h"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_MESH_VERTICES) readonly buffer MeshVerticesBuffer {
  GpuMeshVertex mesh_vertices[];
};
layout(std430, set = 0, binding = HS_BINDING_MESH_INDICES) readonly buffer MeshIndicesBuffer { uint mesh_indices[]; };
layout(std430, set = 0, binding = HS_BINDING_SCREEN_TRIANGLES) writeonly buffer ScreenTrianglesBuffer {
  GpuScreenTriangle screen_triangles[];
};

vec3 vertex_position(uint v) {
  const GpuMeshVertex m = mesh_vertices[v];
  return vec3(m.px, m.py, m.pz);
}

void main() {
  const uint t = dispatch_index();
  if (t >= projection.segment_count / 2u) return;  // segment_count: the 2 screen triangles per triangle
  const mat4 view = projection_view();
  ClipVertex in_v[3];
  in_v[0] = clip_vertex(world_to_view(view, vertex_position(mesh_indices[3u * t])), 0.0, 0.0);
  in_v[1] = clip_vertex(world_to_view(view, vertex_position(mesh_indices[3u * t + 1u])), 1.0, 0.0);
  in_v[2] = clip_vertex(world_to_view(view, vertex_position(mesh_indices[3u * t + 2u])), 0.0, 1.0);
  ClipVertex poly[4];
  const int n = clip_triangle(in_v, projection.clip_triangles != 0u, projection.clip_start, poly);
  [[unroll]] for (int k = 1; k <= 2; ++k) {
    GpuScreenTriangle st = screen_triangle(poly[0], poly[k], poly[k + 1], t, projection.perspective != 0u,
                                           projection.scale, projection.scale_y, projection.offset_x,
                                           projection.offset_y, projection.height, projection.flip_y != 0u,
                                           projection.near_z, projection.far_z);
    if (k + 1 >= n) st.valid = 0u;  // the polygon has no k-th triangle (poly[k + 1] is not set)
    screen_triangles[2u * t + uint(k - 1)] = st;
  }
}
