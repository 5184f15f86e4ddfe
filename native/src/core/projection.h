// A raster projection: world -> view space (looking down -Z) -> pixel coordinates and normalised
// depth. Light views and the camera both reduce to one of these, so the segment and triangle
// rasterizers serve both.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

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
    const float px = perspective ? v.x / z : v.x, py = perspective ? v.y / z : v.y;
    x = px * scale_x + offset_x;
    y = flip_y ? float(height) - (py * scale_y + offset_y) : py * scale_y + offset_y;
  }
  float depth(float z) const { return (z - near_z) / (far_z - near_z); }
};

}  // namespace hs
