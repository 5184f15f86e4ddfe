#include "core/ingest.h"

#include <cmath>
#include <string>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include "core/error.h"

namespace hs {

void check_transform(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r]) || !std::isfinite(float(m[c][r])))
        fail(Status::InvalidArgument, "transform has a non-finite entry");
  const double tolerance = 1e-6;
  if (std::fabs(m[0][3]) > tolerance || std::fabs(m[1][3]) > tolerance || std::fabs(m[2][3]) > tolerance ||
      std::fabs(m[3][3] - 1.0) > tolerance)
    fail(Status::InvalidArgument,
         "transform: the bottom row (elements 3, 7, 11, 15, column-major) must be 0, 0, 0, 1 (was it written "
         "row-major?)");
}

void transform_hair(Strands& strands, const glm::dmat4& m) {
  check_transform(m);
  if (m == glm::dmat4(1.0)) return;
  const glm::mat4 mf(m);
  for (glm::vec3& p : strands.points) p = glm::vec3(mf * glm::vec4(p, 1.0f));
  const float radius_scale = float(std::cbrt(std::fabs(glm::determinant(glm::dmat3(m)))));
  for (float& r : strands.radius) r *= radius_scale;
  validate(strands, "after the transform");
}

void transform_mesh(Mesh& mesh, const glm::dmat4& m) {
  check_transform(m);
  if (m == glm::dmat4(1.0)) return;
  const glm::mat4 mf(m);
  for (glm::vec3& p : mesh.positions) {
    p = glm::vec3(mf * glm::vec4(p, 1.0f));
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      fail(Status::InvalidArgument, "a vertex overflows float after the transform");
  }
  // The cofactor matrix (columns b x c, c x a, a x b) is det * inverse transpose: defined for a
  // singular transform too. Times sign(det), so a mirror keeps outward normals outward.
  const glm::dmat3 a(m);
  const double det = glm::determinant(a);
  const glm::dmat3 cofactor(glm::cross(a[1], a[2]), glm::cross(a[2], a[0]), glm::cross(a[0], a[1]));
  const glm::dmat3 normal_matrix = det < 0.0 ? -cofactor : cofactor;
  for (glm::vec3& n : mesh.normals) {
    const glm::dvec3 t = normal_matrix * glm::dvec3(n);
    const double len = glm::length(t);
    n = len > 0.0 && std::isfinite(len) ? glm::vec3(t / len) : glm::vec3(0.0f);
  }
  if (det < 0.0)
    for (size_t i = 0; i + 2 < mesh.indices.size(); i += 3) std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);
}

}  // namespace hs
