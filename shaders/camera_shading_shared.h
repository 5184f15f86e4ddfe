// The camera view's shading, written once for both backends: each light's irradiance at a point
// and the hair and mesh BRDFs. The CPU (backend/shading.h wraps these over SceneLight) and the
// resolve shader (camera_shading.glsl, over GpuLight) run the same text. Vectors are glm's in C++
// and GLSL's own in the shaders: glm spells them the same. The dialect is shaders/shared_lang.h.
#ifndef HS_CAMERA_SHADING_SHARED_H
#define HS_CAMERA_SHADING_SHARED_H

#include "enums_shared.h"
#include "shared_lang.h"

#ifdef __cplusplus
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
namespace hs::shading {
using namespace hs::glsl;
using glm::dot;
using glm::normalize;
using glm::vec3;
#endif

HS_CONST float kPi = 3.14159265358979f;
// Fragments behind this optical depth from the camera weigh exp(-14) = 8e-7 or less: not shaded.
HS_CONST float kMaxShadedOpticalDepth = 14.0f;
// Blender's Z for "nothing here": what the depth image holds where no surface is seen.
HS_CONST float kEmptyZ = 1.0e10f;

// Irradiance (W/m^2, Blender's units) a light of `type` (HS_LIGHT_*) delivers at p, and the
// direction towards it. `direction`: normalised, the way light travels; `cos_half`: a spot's
// cos(spot_size / 2).
HS_INLINE float light_irradiance(int type, HS_IN(vec3) position, HS_IN(vec3) direction, float power, float cos_half,
                                 float spot_blend, HS_IN(vec3) p, HS_OUT(vec3) to_light) {
  if (type == HS_LIGHT_TYPE_SUN) {
    to_light = -direction;
    return power;  // a sun's strength is irradiance
  }
  const vec3 d = position - p;
  const float r2 = max(dot(d, d), 1e-8f);
  to_light = d / sqrt(r2);
  if (type == HS_LIGHT_TYPE_POINT) return power / (4.0f * kPi * r2);
  if (type == HS_LIGHT_TYPE_SPOT) {
    // Cycles' spot attenuation: the cosine to the axis, cut at the cone, smoothstepped by blend.
    const float cos_axis = dot(-to_light, direction);
    if (cos_axis <= cos_half) return 0.0f;
    float att = cos_axis;
    const float smooth_width = (1.0f - cos_half) * spot_blend;
    const float t = cos_axis - cos_half;
    if (smooth_width > 0.0f && t < smooth_width) {
      const float u = t / smooth_width;
      att *= u * u * (3.0f - 2.0f * u);
    }
    return power / (4.0f * kPi * r2) * att;
  }
  // Area: approximated as a point source with a Lambertian (cosine) lobe about its direction.
  const float cos_emit = max(0.0f, dot(-to_light, direction));
  return power / (kPi * r2) * cos_emit;
}

// Kajiya-Kay's lobe exponents from a roughness (primary, secondary).
HS_INLINE float kajiya_kay_exponent(float roughness, float lobe) {
  const float r = max(0.02f, roughness);
  return lobe / (r * r);
}

// Kajiya-Kay with two shifted lobes (Scheuermann's form), per unit irradiance, divided by pi like a
// diffuse BRDF so a white hair facing the light reads as a white diffuse surface would.
HS_INLINE vec3 kajiya_kay(HS_IN(vec3) T, HS_IN(vec3) L, HS_IN(vec3) E, HS_IN(vec3) color, float exponent1,
                          float exponent2) {
  const float tl = dot(T, L);
  const float sin_tl = sqrt(max(0.0f, 1.0f - tl * tl));
  const vec3 H = normalize(L + E);
  const float th = dot(T, H);
  const float x1 = min(1.0f, max(-1.0f, th + -0.08f));
  const float x2 = min(1.0f, max(-1.0f, th + 0.12f));
  const float spec1 = 0.12f * pow(sqrt(max(0.0f, 1.0f - x1 * x1)), exponent1);
  const float spec2 = 0.35f * pow(sqrt(max(0.0f, 1.0f - x2 * x2)), exponent2);
  return (color * sin_tl + vec3(spec1) + color * spec2) * (1.0f / kPi);
}

// Lambert, for meshes.
HS_INLINE vec3 lambert(HS_IN(vec3) albedo, HS_IN(vec3) n, HS_IN(vec3) L) { return albedo * (max(0.0f, dot(n, L)) / kPi); }

#ifdef __cplusplus
}  // namespace hs::shading
#endif

#endif  // HS_CAMERA_SHADING_SHARED_H
