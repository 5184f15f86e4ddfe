// The projections of points into a raster, written once for both backends: world to view space,
// RasterProjection's view-to-pixel mapping and depth (the camera and the triangle rasterizer), a
// light view's window (LightView::project), and a strand point in raster terms for a light
// (cpu/segment_raster.cpp) and for the camera (cpu/camera_view.cpp). Included by those files,
// core/projection.h and core/light_view.cpp in C++, by bin_project.comp in GLSL, and by
// triangle_raster_shared.h in both. The dialect is shaders/shared_lang.h.
#ifndef HS_PROJECTION_SHARED_H
#define HS_PROJECTION_SHARED_H

#include "raster_shared.h"
#include "shared_lang.h"

#ifdef __cplusplus
#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
namespace hs::raster {
using namespace hs::glsl;
using glm::mat4;
using glm::vec2;
using glm::vec3;
using glm::vec4;
using gpu::GpuPoint;
#endif

// World point p in view space: x right, y up, z the distance along the view axis (view space
// looks down -Z). glm's mat4 * vec4(p, 1) term for term: (c0 x + c1 y) + (c2 z + c3).
HS_INLINE vec3 world_to_view(HS_IN(mat4) m, vec3 p) {
  HS_PRECISE vec4 q = (m[0] * p.x + m[1] * p.y) + (m[2] * p.z + m[3]);
  return vec3(q.x, q.y, -q.z);
}

// RasterProjection::to_pixel: pixel x, y of view-space point v at distance z (> 0 in perspective).
HS_INLINE vec2 raster_to_pixel(vec3 v, float z, bool perspective, float scale_x, float scale_y, float offset_x,
                               float offset_y, int height, bool flip_y) {
  HS_PRECISE float px = perspective ? v.x / z : v.x;
  HS_PRECISE float py = perspective ? v.y / z : v.y;
  HS_PRECISE float x = px * scale_x + offset_x;
  HS_PRECISE float y = py * scale_y + offset_y;
  HS_PRECISE float flipped = float(height) - y;
  return vec2(x, flip_y ? flipped : y);
}

// Normalised linear depth of view distance z.
HS_INLINE float raster_depth(float z, float near_z, float far_z) {
  HS_PRECISE float depth = (z - near_z) / (far_z - near_z);
  return depth;
}

// LightView::project of view-space point v: (texel x, texel y, normalised depth, 1 / view
// distance), the last 1 under an orthographic light. A point behind a perspective light maps
// outside the window, (-1e30, -1e30, 0, 0), and never counts as a lit caster.
HS_INLINE vec4 light_sample(vec3 v, bool perspective, float scale, float center_x, float center_y, int resolution,
                            float near_z, float far_z) {
  HS_PRECISE float x = v.x;
  HS_PRECISE float y = v.y;
  HS_PRECISE float inv_z = 1.0f;
  if (perspective) {
    if (v.z <= 0.0f) return vec4(-1e30f, -1e30f, 0.0f, 0.0f);
    inv_z = 1.0f / v.z;
    x *= inv_z;
    y *= inv_z;
  }
  HS_PRECISE float half_res = 0.5f * float(resolution);
  HS_PRECISE float sx = (x - center_x) * scale + half_res;
  HS_PRECISE float sy = (y - center_y) * scale + half_res;
  return vec4(sx, sy, raster_depth(v.z, near_z, far_z), inv_z);
}

// Strand opacity in [0, 1] after the global scale.
HS_INLINE float point_opacity(float opacity, float opacity_scale) {
  HS_PRECISE float o = opacity * opacity_scale;
  return min(1.0f, o);
}

// A strand point (world position p, radius, opacity) in a light view, for the segment rasterizer.
HS_INLINE GpuPoint light_point(HS_IN(mat4) view, bool perspective, float scale, float center_x, float center_y,
                               int resolution, float near_z, float far_z, float opacity_scale, vec3 p, float radius,
                               float opacity) {
  vec4 s = light_sample(world_to_view(view, p), perspective, scale, center_x, center_y, resolution, near_z, far_z);
  GpuPoint g;
  g.x = s.x;
  g.y = s.y;
  g.depth = s.z;
  g.inv_z = s.w;
  HS_PRECISE float texels_per_unit = perspective ? scale * s.w : scale;  // LightView::texels_per_unit
  HS_PRECISE float width = 2.0f * radius * texels_per_unit;
  g.width = width;
  g.opacity = point_opacity(opacity, opacity_scale);
  return g;
}

// A strand point in the camera raster (RasterProjection's mapping). Points outside
// [clip_start, clip_end] go off-raster, so their segments are not drawn (not clipped).
HS_INLINE GpuPoint camera_point(HS_IN(mat4) view, bool perspective, float scale_x, float scale_y, float offset_x,
                                float offset_y, int height, bool flip_y, float near_z, float far_z, float clip_start,
                                float clip_end, float opacity_scale, vec3 p, float radius, float opacity) {
  vec3 v = world_to_view(view, p);
  GpuPoint g;
  if (v.z < clip_start || v.z > clip_end) {
    g.x = -1e30f;
    g.y = -1e30f;
    g.depth = 0.0f;
    g.inv_z = 1.0f;
    g.width = 0.0f;
    g.opacity = 0.0f;
    return g;
  }
  vec2 xy = raster_to_pixel(v, v.z, perspective, scale_x, scale_y, offset_x, offset_y, height, flip_y);
  g.x = xy.x;
  g.y = xy.y;
  g.depth = raster_depth(v.z, near_z, far_z);
  HS_PRECISE float inv_z = perspective ? 1.0f / v.z : 1.0f;
  HS_PRECISE float width = 2.0f * radius * scale_x * inv_z;
  g.inv_z = inv_z;
  g.width = width;
  g.opacity = point_opacity(opacity, opacity_scale);
  return g;
}

#ifdef __cplusplus
}  // namespace hs::raster
#endif

#endif  // HS_PROJECTION_SHARED_H
