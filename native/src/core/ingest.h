// Object -> world for hair and meshes: the one convention of every way in (the C API's
// HSHairDesc / HSMeshDesc transforms and the scene file's "transform" keys).
//
//   points     by the affine transform M;
//   radius     by cbrt(|det M3|), M3 the 3x3 part: the object's uniform scale. A radius is given in
//              the hair object's space and scales with the object, as Blender's users expect (a
//              groom scaled 2x has strands twice as thick);
//   normals    by the inverse transpose of M3, renormalised (zero normals stay zero);
//   winding    reversed where det M3 < 0 (a mirror), so that winding and normals keep agreeing.
//
// Identity leaves the data untouched. The transform must be finite with bottom row 0, 0, 0, 1;
// a singular one is allowed (a Blender object scaled to 0: its hair gets radius 0).
#pragma once

#include <glm/mat4x4.hpp>

#include "core/scene.h"
#include "core/strands.h"

namespace hs {

// Throws InvalidArgument unless `m` is finite and affine (bottom row 0, 0, 0, 1 within 1e-6).
void check_transform(const glm::dmat4& m);

// Transforms `strands` (already validated) to world space; validates the result, so a point or
// radius that overflows float is refused ("after the transform: ...").
void transform_hair(Strands& strands, const glm::dmat4& object_to_world);

// Transforms `mesh` (finite positions and normals) to world space; refuses a vertex that overflows.
void transform_mesh(Mesh& mesh, const glm::dmat4& object_to_world);

}  // namespace hs
