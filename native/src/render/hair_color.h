// Hair colour as Cycles' Principled Hair BSDF defines it. Melanin concentrations give an absorption
// coefficient sigma_a; the colour shown is the reflectance that Cycles' "direct colouring" maps to
// the same sigma_a, so a groom set up for Cycles gets the same hue here.
#pragma once

#include <glm/vec3.hpp>

#include "core/scene.h"

namespace hs::render {

// sigma_a from eumelanin and pheomelanin concentrations (Cycles' sigma_from_concentration).
glm::vec3 sigma_from_concentration(float eumelanin, float pheomelanin);
// sigma_a from a reflectance colour and the radial roughness (Cycles' sigma_from_reflectance).
glm::vec3 sigma_from_reflectance(const glm::vec3& color, float radial_roughness);
// The inverse of sigma_from_reflectance.
glm::vec3 reflectance_from_sigma(const glm::vec3& sigma, float radial_roughness);
// The linear RGB colour of a material: its colour, or its melanin (remapped 0..1 -> 0..inf as
// Cycles does, split by redness, plus the tint's absorption) converted back to a reflectance.
glm::vec3 hair_color(const HairMaterial& material);

}  // namespace hs::render
