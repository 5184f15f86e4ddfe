// What a context holds between calls: the hair, meshes and lights handed over through the API.
#pragma once

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/light_view.h"
#include "core/strands.h"

namespace hs {

struct Mesh {
  std::vector<glm::vec3> positions;  // world space
  std::vector<uint32_t> indices;     // 3 per triangle
};

struct Scene {
  std::vector<Strands> hair;
  std::vector<Mesh> meshes;
  std::vector<Light> lights;

  std::vector<const Strands*> hair_pointers() const {
    std::vector<const Strands*> out;
    for (const Strands& s : hair) out.push_back(&s);
    return out;
  }
};

}  // namespace hs
