// Shading of the camera view on the CPU: the shared kernels of shaders/camera_shading_shared.h (the
// text the resolve shader runs too) over the scene's own types.
#pragma once

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "camera_shading_shared.h"
#include "core/scene.h"
#include "core/settings.h"

namespace hs {

using shading::kEmptyZ;
using shading::kMaxShadedOpticalDepth;
using shading::kPi;

// The eye optical depth past which the resolve shades no fragment (shading::resolve_reaches):
// Settings::resolve_cutoff, where a fragment's weight a exp(-T_front) is below exp(-cutoff); off
// (0): kMaxShadedOpticalDepth alone, the image as before the setting.
inline float resolve_cutoff(const Settings& s) {
  return s.resolve_cutoff > 0.0f ? std::min(s.resolve_cutoff, kMaxShadedOpticalDepth) : kMaxShadedOpticalDepth;
}

// A light's operands of shading::light_irradiance that do not depend on the receiver, derived once.
struct LightTerms {
  int type;
  glm::vec3 position, direction;  // direction normalised (a point light's is unused)
  float power, cos_half, spot_blend;

  explicit LightTerms(const SceneLight& l)
      : type(int(l.view.type)),
        position(l.view.position),
        direction(l.view.type == LightType::Point ? l.view.direction : glm::normalize(l.view.direction)),
        power(l.shading.power),
        cos_half(l.view.type == LightType::Spot ? std::cos(0.5f * l.shading.spot_size) : 0.0f),
        spot_blend(l.shading.spot_blend) {}
  float irradiance(const glm::vec3& p, glm::vec3& to_light) const {
    return shading::light_irradiance(type, position, direction, power, cos_half, spot_blend, p, to_light);
  }
};

// Irradiance (W/m^2, Blender's units) a light delivers at p, and the direction towards it.
inline float light_irradiance(const SceneLight& l, const glm::vec3& p, glm::vec3& to_light) {
  return LightTerms(l).irradiance(p, to_light);
}

struct HairShading {
  glm::vec3 color;
  float exponent1, exponent2;  // primary and secondary lobe exponents from the roughness
};

inline HairShading hair_shading(const glm::vec3& color, float roughness) {
  return {color, shading::kajiya_kay_exponent(roughness, 2.0f), shading::kajiya_kay_exponent(roughness, 1.0f)};
}

inline glm::vec3 kajiya_kay(const glm::vec3& T, const glm::vec3& L, const glm::vec3& E, const HairShading& h) {
  return shading::kajiya_kay(T, L, E, h.color, h.exponent1, h.exponent2);
}

using shading::lambert;

}  // namespace hs
