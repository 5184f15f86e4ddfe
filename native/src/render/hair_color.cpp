#include "render/hair_color.h"

#include <algorithm>
#include <cmath>

namespace hs::render {
namespace {
float roughness_factor(float x) {
  return (((((0.245f * x) + 5.574f) * x - 10.73f) * x + 2.532f) * x - 0.215f) * x + 5.969f;
}
}  // namespace

glm::vec3 sigma_from_concentration(float eumelanin, float pheomelanin) {
  return eumelanin * glm::vec3(0.506f, 0.841f, 1.653f) + pheomelanin * glm::vec3(0.343f, 0.733f, 1.924f);
}

glm::vec3 sigma_from_reflectance(const glm::vec3& color, float radial_roughness) {
  const float f = roughness_factor(radial_roughness);
  glm::vec3 s;
  for (int i = 0; i < 3; ++i) {
    const float l = std::log(std::max(color[i], 1e-6f)) / f;
    s[i] = l * l;
  }
  return s;
}

glm::vec3 reflectance_from_sigma(const glm::vec3& sigma, float radial_roughness) {
  const float f = roughness_factor(radial_roughness);
  glm::vec3 c;
  for (int i = 0; i < 3; ++i) c[i] = std::exp(-std::sqrt(std::max(sigma[i], 0.0f)) * f);
  return c;
}

glm::vec3 hair_color(const HairMaterial& m) {
  if (m.mode == HairMaterial::Mode::Color) return glm::max(m.color, glm::vec3(0.0f));
  const float melanin = -std::log(std::max(1.0f - m.melanin, 0.0001f));
  const float eu = melanin * (1.0f - m.melanin_redness), pheo = melanin * m.melanin_redness;
  const glm::vec3 sigma = sigma_from_concentration(eu, pheo) + sigma_from_reflectance(m.tint, m.radial_roughness);
  return reflectance_from_sigma(sigma, m.radial_roughness);
}

}  // namespace hs::render
