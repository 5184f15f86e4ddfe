// Mesh pass "mesh setup", one invocation per triangle: triangle_raster.cpp's view transform,
// near-plane clipping (z >= clip_start, Sutherland-Hodgman on one plane: up to a quad) and
// projection, into up to two screen triangles at 2t and 2t + 1, in the CPU's order and arithmetic.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_MESH_VERTICES) readonly buffer MeshVerticesBuffer {
  GpuMeshVertex mesh_vertices[];
};
layout(std430, set = 0, binding = HS_BINDING_MESH_INDICES) readonly buffer MeshIndicesBuffer { uint mesh_indices[]; };
layout(std430, set = 0, binding = HS_BINDING_SCREEN_TRIANGLES) writeonly buffer ScreenTrianglesBuffer {
  GpuScreenTriangle screen_triangles[];
};

struct ClipVertex {
  vec3 view;  // view space, z a positive distance
  float b1, b2;
};

vec4 column(int c) {
  return vec4(projection.view[4 * c], projection.view[4 * c + 1], projection.view[4 * c + 2],
              projection.view[4 * c + 3]);
}

vec3 to_view(uint v) {
  const GpuMeshVertex m = mesh_vertices[v];
  precise vec4 q = (column(0) * m.px + column(1) * m.py) + (column(2) * m.pz + column(3));
  return vec3(q.x, q.y, -q.z);
}

void main() {
  const uint t = dispatch_index();
  if (t >= projection.segment_count / 2u) return;  // segment_count: the 2 screen triangles per triangle
  ClipVertex in_v[3];
  in_v[0] = ClipVertex(to_view(mesh_indices[3u * t]), 0.0, 0.0);
  in_v[1] = ClipVertex(to_view(mesh_indices[3u * t + 1u]), 1.0, 0.0);
  in_v[2] = ClipVertex(to_view(mesh_indices[3u * t + 2u]), 0.0, 1.0);
  ClipVertex poly[4];
  int n = 0;
  const float clip_z = projection.clip_start;
  if (projection.clip_triangles == 0u) {
    poly[0] = in_v[0], poly[1] = in_v[1], poly[2] = in_v[2];
    n = 3;
  } else {
    [[unroll]] for (int i = 0; i < 3; ++i) {
      const ClipVertex a = in_v[i], b = in_v[(i + 1) % 3];
      const bool a_in = a.view.z >= clip_z, b_in = b.view.z >= clip_z;
      if (a_in) poly[n++] = a;
      if (a_in != b_in) {
        precise float s = (clip_z - a.view.z) / (b.view.z - a.view.z);
        precise vec3 v = a.view + s * (b.view - a.view);
        precise float b1 = a.b1 + s * (b.b1 - a.b1), b2 = a.b2 + s * (b.b2 - a.b2);
        poly[n++] = ClipVertex(v, b1, b2);
      }
    }
  }
  const bool perspective = projection.perspective != 0u;
  [[unroll]] for (int k = 1; k <= 2; ++k) {
    GpuScreenTriangle st;
    st.triangle = t;
    st.valid = 0u;
    float X[3], Y[3], Q[3], DQ[3], B1Q[3], B2Q[3];
    [[unroll]] for (int i = 0; i < 3; ++i) {
      const ClipVertex v = poly[i == 0 ? 0 : (i == 1 ? k : k + 1)];
      precise float px = perspective ? v.view.x / v.view.z : v.view.x;
      precise float py = perspective ? v.view.y / v.view.z : v.view.y;
      precise float x = px * projection.scale + projection.offset_x;
      X[i] = x;
      precise float y = py * projection.scale_y + projection.offset_y;
      Y[i] = projection.flip_y != 0u ? float(projection.height) - y : y;
      precise float q = perspective ? 1.0 / v.view.z : 1.0;
      precise float depth = (v.view.z - projection.near_z) / (projection.far_z - projection.near_z);
      Q[i] = q;
      DQ[i] = depth * q;
      B1Q[i] = v.b1 * q;
      B2Q[i] = v.b2 * q;
    }
    st.x0 = X[0], st.x1 = X[1], st.x2 = X[2], st.y0 = Y[0], st.y1 = Y[1], st.y2 = Y[2];
    st.q0 = Q[0], st.q1 = Q[1], st.q2 = Q[2], st.dq0 = DQ[0], st.dq1 = DQ[1], st.dq2 = DQ[2];
    st.b1q0 = B1Q[0], st.b1q1 = B1Q[1], st.b1q2 = B1Q[2], st.b2q0 = B2Q[0], st.b2q1 = B2Q[1], st.b2q2 = B2Q[2];
    st.min_y = min(Y[0], min(Y[1], Y[2]));
    st.max_y = max(Y[0], max(Y[1], Y[2]));
    precise float sum = X[0] + X[1] + X[2] + Y[0] + Y[1] + Y[2];
    const bool finite = !isnan(sum) && !isinf(sum);
    if (k + 1 < n && finite && !(st.max_y < 0.0 || st.min_y > float(projection.height))) st.valid = 1u;
    screen_triangles[2u * t + uint(k - 1)] = st;
  }
}
