// A raster projection: world -> view space (looking down -Z) -> pixel coordinates and normalised
// depth. Light views and the camera both reduce to one of these, so the segment and triangle
// rasterizers serve both.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "projection_shared.h"

namespace hs {

struct RasterProjection {
  glm::mat4 world_to_view{1.0f};  // view space: x right, y up, looking down -Z
  bool perspective = false;
  float scale_x = 1.0f, scale_y = 1.0f;    // pixels per view unit (ortho) or per unit of tan (perspective)
  float offset_x = 0.0f, offset_y = 0.0f;  // pixel of the view axis
  float near_z = 0.0f, far_z = 1.0f;       // depth = (z - near) / (far - near), z = distance along -Z
  int width = 1, height = 1;
  bool flip_y = false;                     // images: row 0 at the top, so pixel y grows downward

  // Pixel x, y of a view-space point at distance z (> 0 for perspective).
  void to_pixel(const glm::vec3& v, float z, float& x, float& y) const {
    const glm::vec2 p = raster::raster_to_pixel(v, z, perspective, scale_x, scale_y, offset_x, offset_y, height, flip_y);
    x = p.x;
    y = p.y;
  }
  float depth(float z) const { return raster::raster_depth(z, near_z, far_z); }
};

}  // namespace hs
