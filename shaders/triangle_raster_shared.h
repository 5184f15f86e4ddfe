// The triangle rasterizer's kernel, written once for both backends: near-plane clipping of one
// triangle in view space and its projection into screen triangles (setup), the pixels a screen
// triangle can cover, and the edge functions and perspective-correct interpolation at a pixel
// centre. The CPU (cpu/triangle_raster.cpp) sets up triangles in parallel, then walks bands of
// rows; the device has one invocation per triangle (mesh_setup.comp), per screen triangle
// (bin_tiles.comp's binning) and per pixel (mesh_raster.comp). Both run the functions below, so a
// pixel gets the same surface, to the bit. The dialect is shaders/shared_lang.h.
#ifndef HS_TRIANGLE_RASTER_SHARED_H
#define HS_TRIANGLE_RASTER_SHARED_H

#include "projection_shared.h"
#include "raster_shared.h"
#include "shared_lang.h"

#ifdef __cplusplus
namespace hs::raster {
using gpu::GpuScreenTriangle;
#endif

// A vertex during clipping: view space (z a positive distance) and the barycentrics of the
// original triangle's vertices 1 and 2.
struct ClipVertex {
  vec3 view;
  float b1;
  float b2;
};

HS_INLINE ClipVertex clip_vertex(vec3 view, float b1, float b2) {
  ClipVertex v;
  v.view = view;
  v.b1 = b1;
  v.b2 = b2;
  return v;
}

// Clips a triangle against z >= clip_z (Sutherland-Hodgman on one plane) into poly[0, n), a
// triangle or a quad; n < 3 when nothing is left. Without `clip` the triangle is kept as is.
HS_INLINE int clip_triangle(ClipVertex in_v[3], bool clip, float clip_z, HS_INOUT_ARRAY ClipVertex poly[4]) {
  if (!clip) {
    poly[0] = in_v[0];
    poly[1] = in_v[1];
    poly[2] = in_v[2];
    return 3;
  }
  int n = 0;
  HS_UNROLL for (int i = 0; i < 3; ++i) {
    ClipVertex a = in_v[i];
    ClipVertex b = in_v[(i + 1) % 3];
    bool a_in = a.view.z >= clip_z;
    bool b_in = b.view.z >= clip_z;
    if (a_in) poly[n++] = a;
    if (a_in != b_in) {
      HS_PRECISE float s = (clip_z - a.view.z) / (b.view.z - a.view.z);
      HS_PRECISE vec3 v = a.view + s * (b.view - a.view);
      HS_PRECISE float b1 = a.b1 + s * (b.b1 - a.b1);
      HS_PRECISE float b2 = a.b2 + s * (b.b2 - a.b2);
      poly[n++] = clip_vertex(v, b1, b2);
    }
  }
  return n;
}

// Screen triangle (a, b, c) of source triangle `triangle`, projected with RasterProjection's
// mapping; valid unless a coordinate is not finite or it lies wholly above or below the raster.
HS_INLINE GpuScreenTriangle screen_triangle(HS_IN(ClipVertex) a, HS_IN(ClipVertex) b, HS_IN(ClipVertex) c,
                                            uint triangle, bool perspective, float scale_x, float scale_y,
                                            float offset_x, float offset_y, int height, bool flip_y, float near_z,
                                            float far_z) {
  GpuScreenTriangle st;
  st.triangle = triangle;
  vec2 p0 = raster_to_pixel(a.view, a.view.z, perspective, scale_x, scale_y, offset_x, offset_y, height, flip_y);
  vec2 p1 = raster_to_pixel(b.view, b.view.z, perspective, scale_x, scale_y, offset_x, offset_y, height, flip_y);
  vec2 p2 = raster_to_pixel(c.view, c.view.z, perspective, scale_x, scale_y, offset_x, offset_y, height, flip_y);
  st.x0 = p0.x;
  st.x1 = p1.x;
  st.x2 = p2.x;
  st.y0 = p0.y;
  st.y1 = p1.y;
  st.y2 = p2.y;
  // Perspective-correct weights: each attribute is stored times q = 1 / z (1 orthographic).
  HS_PRECISE float q0 = perspective ? 1.0f / a.view.z : 1.0f;
  HS_PRECISE float q1 = perspective ? 1.0f / b.view.z : 1.0f;
  HS_PRECISE float q2 = perspective ? 1.0f / c.view.z : 1.0f;
  HS_PRECISE float dq0 = raster_depth(a.view.z, near_z, far_z) * q0;
  HS_PRECISE float dq1 = raster_depth(b.view.z, near_z, far_z) * q1;
  HS_PRECISE float dq2 = raster_depth(c.view.z, near_z, far_z) * q2;
  HS_PRECISE float b1q0 = a.b1 * q0;
  HS_PRECISE float b1q1 = b.b1 * q1;
  HS_PRECISE float b1q2 = c.b1 * q2;
  HS_PRECISE float b2q0 = a.b2 * q0;
  HS_PRECISE float b2q1 = b.b2 * q1;
  HS_PRECISE float b2q2 = c.b2 * q2;
  st.q0 = q0;
  st.q1 = q1;
  st.q2 = q2;
  st.dq0 = dq0;
  st.dq1 = dq1;
  st.dq2 = dq2;
  st.b1q0 = b1q0;
  st.b1q1 = b1q1;
  st.b1q2 = b1q2;
  st.b2q0 = b2q0;
  st.b2q1 = b2q1;
  st.b2q2 = b2q2;
  st.min_y = min(st.y0, min(st.y1, st.y2));
  st.max_y = max(st.y0, max(st.y1, st.y2));
  HS_PRECISE float sum = st.x0 + st.x1 + st.x2 + st.y0 + st.y1 + st.y2;
  bool finite = !isnan(sum) && !isinf(sum);
  st.valid = finite && !(st.max_y < 0.0f || st.min_y > float(height)) ? 1u : 0u;
  return st;
}

// The pixels [x0, x1] x [y0, y1] whose centres lie in the triangle's bounding box, clamped to the
// width x height raster; false if none.
HS_INLINE bool triangle_pixels(HS_IN(GpuScreenTriangle) st, int width, int height, HS_OUT(int) x0, HS_OUT(int) y0,
                               HS_OUT(int) x1, HS_OUT(int) y1) {
  x0 = 0;
  y0 = 0;
  x1 = 0;
  y1 = 0;
  // Clamped in float first: int() of a huge float (a vertex near the clip plane) is undefined.
  HS_PRECISE float fx0 = max(0.0f, min(st.x0, min(st.x1, st.x2)) - 0.5f);
  HS_PRECISE float fx1 = min(float(width - 1), max(st.x0, max(st.x1, st.x2)) - 0.5f);
  HS_PRECISE float fy0 = max(0.0f, ceil(st.min_y - 0.5f));
  HS_PRECISE float fy1 = min(float(height - 1), floor(st.max_y - 0.5f));
  if (fx0 > fx1 || fy0 > fy1) return false;
  x0 = int(ceil(fx0));
  x1 = int(floor(fx1));
  y0 = int(fy0);
  y1 = int(fy1);
  return true;
}

// 1 / the triangle's signed screen area (twice it); false for a degenerate triangle.
HS_INLINE bool triangle_inv_area(HS_IN(GpuScreenTriangle) st, HS_OUT(float) inv_area) {
  inv_area = 0.0f;
  HS_PRECISE float area = (st.x1 - st.x0) * (st.y2 - st.y0) - (st.x2 - st.x0) * (st.y1 - st.y0);
  if (abs(area) < 1e-12f) return false;
  HS_PRECISE float inv = 1.0f / area;
  inv_area = inv;
  return true;
}

// Screen-space barycentrics w of the point (cx, cy) from edge functions (either winding); false
// where it lies outside the triangle.
HS_INLINE bool triangle_weights(HS_IN(GpuScreenTriangle) st, float inv_area, float cx, float cy, HS_OUT(vec3) w) {
  HS_PRECISE float w0 = ((st.x1 - cx) * (st.y2 - cy) - (st.x2 - cx) * (st.y1 - cy)) * inv_area;
  HS_PRECISE float w1 = ((st.x2 - cx) * (st.y0 - cy) - (st.x0 - cx) * (st.y2 - cy)) * inv_area;
  HS_PRECISE float w2 = 1.0f - w0 - w1;
  w = vec3(w0, w1, w2);
  return !(w0 < 0.0f || w1 < 0.0f || w2 < 0.0f);
}

// The normalised depth at weights w, and q there (the divisor of every attribute).
HS_INLINE float triangle_depth(HS_IN(GpuScreenTriangle) st, vec3 w, HS_OUT(float) q) {
  HS_PRECISE float qw = w.x * st.q0 + w.y * st.q1 + w.z * st.q2;
  HS_PRECISE float depth = (w.x * st.dq0 + w.y * st.dq1 + w.z * st.dq2) / qw;
  q = qw;
  return depth;
}

// The perspective-correct barycentrics (b1, b2) of the source triangle's vertices 1 and 2.
HS_INLINE vec2 triangle_barycentrics(HS_IN(GpuScreenTriangle) st, vec3 w, float q) {
  HS_PRECISE float b1 = (w.x * st.b1q0 + w.y * st.b1q1 + w.z * st.b1q2) / q;
  HS_PRECISE float b2 = (w.x * st.b2q0 + w.y * st.b2q1 + w.z * st.b2q2) / q;
  return vec2(b1, b2);
}

#ifdef __cplusplus
}  // namespace hs::raster
#endif

#endif  // HS_TRIANGLE_RASTER_SHARED_H
