// The camera view's resolve and composite, written once for both backends: per pixel, each hair
// fragment is weighted by its transmittance from the camera, w = a exp(-T_front), and shaded; the
// weights are then normalised to the pixel's exact total opacity, the mesh surface under it is
// shaded, and hair is composited over mesh over a transparent background. The CPU
// (cpu/camera_view.cpp) and the resolve shader (camera_resolve.comp) run the same text; what
// differs is only where the sums live (a typed array on the CPU, one invocation's registers on the
// device). The dialect is shaders/shared_lang.h.
#ifndef HS_CAMERA_RESOLVE_SHARED_H
#define HS_CAMERA_RESOLVE_SHARED_H

#include "camera_shading_shared.h"
#include "shared_lang.h"

#ifdef __cplusplus
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
namespace hs::shading {
using glm::cross;
#endif

// Optical depth in front at which a pixel's hair reaches 50 % opacity: its depth there is the
// hair's Z.
HS_CONST float kHalfOpacityDepth = 0.69314718f;  // ln 2
// The hair depth where no fragment reached 50 % opacity (> 1: off the normalised range).
HS_CONST float kNoHairDepth = 3.0e38f;

// One pixel's sums over its hair fragments.
struct ResolveSums {
  vec3 rgb;           // sum of w (radiance + ambient colour)
  float w;            // sum of w
  float wv;           // sum of w V (V: the irradiance-weighted light visibility)
  float half_depth1;  // the nearest depth where T_front + b reaches ln 2, plus 1; 0 while none has
};

HS_INLINE ResolveSums resolve_sums() {
  ResolveSums s;
  s.rgb = vec3(0.0f);
  s.w = 0.0f;
  s.wv = 0.0f;
  s.half_depth1 = 0.0f;
  return s;
}

// A fragment at `depth` with optical weight b and T_front in front of it. Returns false where it
// lies past `cutoff` (Settings::resolve_cutoff, at most kMaxShadedOpticalDepth: exp(-14) = 8e-7),
// too deep to weigh more than exp(-cutoff): the caller then neither shades it nor adds it. The
// pixel's hair depth counts it either way.
HS_INLINE bool resolve_reaches(HS_INOUT(ResolveSums) s, float T_front, float b, float depth, float cutoff) {
  if (T_front + b >= kHalfOpacityDepth)
    s.half_depth1 = s.half_depth1 == 0.0f ? depth + 1.0f : min(s.half_depth1, depth + 1.0f);
  return !(T_front > cutoff);
}

HS_INLINE float resolve_weight(float a, float T_front) { return a * exp(-T_front); }

HS_INLINE void resolve_add(HS_INOUT(ResolveSums) s, float w, HS_IN(vec3) radiance, float ambient, HS_IN(vec3) color,
                           float visibility) {
  s.rgb += w * (radiance + ambient * color);
  s.w += w;
  s.wv += w * visibility;
}

// The pixel's hair: total opacity is exact in every blending mode (sum b is order-independent,
// T_total); the weights only distribute it, so they are normalised to it.
struct ResolvedHair {
  vec3 rgb;          // premultiplied
  float alpha;
  float visibility;  // 1 where no hair
  float depth;       // normalised; kNoHairDepth where none
};

HS_INLINE ResolvedHair resolve_hair(HS_IN(ResolveSums) s, float T_total) {
  ResolvedHair h;
  h.rgb = vec3(0.0f);
  h.alpha = 0.0f;
  h.visibility = 1.0f;
  h.depth = kNoHairDepth;
  if (s.w > 0.0f) {
    h.alpha = 1.0f - exp(-T_total);
    h.rgb = s.rgb * (h.alpha / s.w);
    h.visibility = s.wv / s.w;
    if (s.half_depth1 > 0.0f) h.depth = s.half_depth1 - 1.0f;
  }
  return h;
}

// The direction from p to the camera (its position under perspective, else against its view).
HS_INLINE vec3 to_eye(bool perspective, HS_IN(vec3) eye, HS_IN(vec3) view_direction, HS_IN(vec3) p) {
  return perspective ? normalize(eye - p) : -view_direction;
}

// The shading normal of a mesh surface at barycentrics (b1, b2) of triangle (P0, P1, P2) with vertex
// normals N0..N2 (zero: flat, the face normal), turned to the side the camera sees.
HS_INLINE vec3 surface_normal(HS_IN(vec3) P0, HS_IN(vec3) P1, HS_IN(vec3) P2, HS_IN(vec3) N0, HS_IN(vec3) N1,
                              HS_IN(vec3) N2, float b1, float b2, HS_IN(vec3) eye_direction) {
  const float b0 = 1.0f - b1 - b2;
  vec3 n = b0 * N0 + b1 * N1 + b2 * N2;
  if (dot(n, n) < 1e-12f) n = cross(P1 - P0, P2 - P0);
  n = normalize(n);
  if (dot(n, eye_direction) < 0.0f) n = -n;
  return n;
}

HS_INLINE vec3 surface_point(HS_IN(vec3) P0, HS_IN(vec3) P1, HS_IN(vec3) P2, float b1, float b2) {
  const float b0 = 1.0f - b1 - b2;
  return b0 * P0 + b1 * P1 + b2 * P2;
}

// Hair over the mesh (if the pixel has one) over a transparent background.
struct CompositedPixel {
  vec3 rgb;  // premultiplied
  float a;
  float z;   // Blender's Z: camera distance of the visible surface, kEmptyZ where nothing
  float visibility;
};

HS_INLINE CompositedPixel composite(HS_IN(ResolvedHair) hair, bool mesh, HS_IN(vec3) mesh_rgb, float mesh_visibility,
                                    float mesh_depth, float clip_start, float clip_range) {
  CompositedPixel c;
  c.rgb = hair.rgb + (mesh ? (1.0f - hair.alpha) * mesh_rgb : vec3(0.0f));
  c.a = mesh ? 1.0f : hair.alpha;
  const float d = hair.depth <= 1.0f ? hair.depth : (mesh ? mesh_depth : -1.0f);
  c.z = d >= 0.0f ? clip_start + d * clip_range : kEmptyZ;
  c.visibility = hair.alpha * hair.visibility + (1.0f - hair.alpha) * (mesh ? mesh_visibility : 1.0f);
  return c;
}

#ifdef __cplusplus
}  // namespace hs::shading
#endif

#endif  // HS_CAMERA_RESOLVE_SHARED_H
