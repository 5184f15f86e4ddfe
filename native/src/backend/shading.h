// Shading of the camera view: each light's irradiance at a point and the hair and mesh BRDFs, as
// both backends' camera views apply them. shaders/camera_shading.glsl mirrors these functions one to
// one (same names, same arithmetic); edit the two files together.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/scene.h"

namespace hs {

constexpr float kPi = 3.14159265358979f;
// Fragments behind this optical depth from the camera weigh exp(-14) = 8e-7 or less: not shaded.
constexpr float kMaxShadedOpticalDepth = 14.0f;

// Irradiance (W/m^2, Blender's units) a light delivers at p, and the direction towards it.
inline float light_irradiance(const SceneLight& l, const glm::vec3& p, glm::vec3& to_light) {
  const LightShading& s = l.shading;
  if (l.view.type == LightType::Sun) {
    to_light = -glm::normalize(l.view.direction);
    return s.power;  // a sun's strength is irradiance
  }
  const glm::vec3 d = l.view.position - p;
  const float r2 = std::max(glm::dot(d, d), 1e-8f);
  to_light = d / std::sqrt(r2);
  switch (l.view.type) {
    case LightType::Point: return s.power / (4.0f * kPi * r2);
    case LightType::Spot: {
      // Cycles' spot attenuation: the cosine to the axis, cut at the cone, smoothstepped by blend.
      const float cos_axis = glm::dot(-to_light, glm::normalize(l.view.direction));
      const float cos_half = std::cos(0.5f * s.spot_size);
      if (cos_axis <= cos_half) return 0.0f;
      float att = cos_axis;
      const float smooth = (1.0f - cos_half) * s.spot_blend;
      const float t = cos_axis - cos_half;
      if (smooth > 0.0f && t < smooth) {
        const float x = t / smooth;
        att *= x * x * (3.0f - 2.0f * x);
      }
      return s.power / (4.0f * kPi * r2) * att;
    }
    case LightType::Area: {
      // Approximated as a point source with a Lambertian (cosine) lobe about its direction.
      const float cos_emit = std::max(0.0f, glm::dot(-to_light, glm::normalize(l.view.direction)));
      return s.power / (kPi * r2) * cos_emit;
    }
    case LightType::Sun: break;
  }
  return 0.0f;
}

struct HairShading {
  glm::vec3 color;
  float exponent1, exponent2;  // primary and secondary lobe exponents from the roughness
};

inline HairShading hair_shading(const glm::vec3& color, float roughness) {
  const float r = std::max(0.02f, roughness);
  return {color, 2.0f / (r * r), 1.0f / (r * r)};
}

// Kajiya-Kay with two shifted lobes (Scheuermann's form), per unit irradiance, divided by pi like a
// diffuse BRDF so a white hair facing the light reads as a white diffuse surface would.
inline glm::vec3 kajiya_kay(const glm::vec3& T, const glm::vec3& L, const glm::vec3& E, const HairShading& h) {
  const float tl = glm::dot(T, L);
  const float sin_tl = std::sqrt(std::max(0.0f, 1.0f - tl * tl));
  const glm::vec3 H = glm::normalize(L + E);
  const float th = glm::dot(T, H);
  const auto lobe = [&](float shift, float exponent) {
    const float x = std::min(1.0f, std::max(-1.0f, th + shift));
    return std::pow(std::sqrt(std::max(0.0f, 1.0f - x * x)), exponent);
  };
  const float spec1 = 0.12f * lobe(-0.08f, h.exponent1);
  const float spec2 = 0.35f * lobe(0.12f, h.exponent2);
  return (h.color * sin_tl + glm::vec3(spec1) + h.color * spec2) * (1.0f / kPi);
}

// Lambert, for meshes.
inline glm::vec3 lambert(const glm::vec3& albedo, const glm::vec3& n, const glm::vec3& L) {
  return albedo * (std::max(0.0f, glm::dot(n, L)) / kPi);
}

}  // namespace hs
