// A light's view of the shadow casters: orthographic for sun lights, perspective for spot and
// point lights. The view is fitted to the casters' points so the whole groom lands on the map and
// its depth range spans [0, 1] ("normalised linear depth", ALGORITHM.md).
#pragma once

#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "core/projection.h"
#include "enums_shared.h"

namespace hs {

// Numbered by shaders/enums_shared.h, which the shaders read too.
enum class LightType { Sun = HS_LIGHT_TYPE_SUN, Point = HS_LIGHT_TYPE_POINT, Spot = HS_LIGHT_TYPE_SPOT, Area = HS_LIGHT_TYPE_AREA };

struct Light {
  LightType type = LightType::Sun;
  glm::vec3 position{0.0f};            // point, spot, area
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // the way light travels (sun, spot, area)
  int shadow_resolution = 0;           // 0 = use Settings::shadow_resolution
  float kernel_width = 0.0f;           // shadow softness override in texels; 0 = Settings::kernel_width
};

// Where a world point lands in the light view.
struct LightSample {
  float x, y;       // texel coordinates, [0, res) covers the map; texel i has its centre at i + 0.5
  float depth;      // normalised linear depth in [0, 1] between near and far
  float inv_view_z; // 1 / view-space distance along the light axis (1 for orthographic)
};

class LightView {
 public:
  // Fits a view to `points` (the casters). Throws hs::Error(InvalidArgument) for an empty set, a
  // degenerate light, or a perspective light inside (or too close to) the casters' hull.
  static LightView fit(const Light& light, const std::vector<glm::vec3>& points, int resolution);

  // shaders/projection_shared.h's light_sample, which the device runs too.
  LightSample project(const glm::vec3& p) const;
  bool perspective() const { return perspective_; }
  int resolution() const { return resolution_; }
  float near_z() const { return near_; }
  float far_z() const { return far_; }
  // Texels per world unit for a length seen at view distance z (orthographic: any z).
  float texels_per_unit(float inv_view_z) const { return perspective_ ? scale_ * inv_view_z : scale_; }
  const glm::mat4& view_matrix() const { return view_; }
  // project()'s window: texels per unit (of tan angle, perspective) and the window centre.
  float scale() const { return scale_; }
  float center_x() const { return center_x_; }
  float center_y() const { return center_y_; }
  // The same mapping as project(), for the triangle rasterizer.
  RasterProjection raster_projection() const;
  std::string describe() const;

 private:
  glm::mat4 view_{1.0f};   // world -> light space, looking down -Z; view_z = -z_light
  bool perspective_ = false;
  int resolution_ = 0;
  float scale_ = 1.0f;      // ortho: texels per world unit; perspective: texels per unit of tan angle
  float center_x_ = 0.0f;   // window centre (ortho: world units; perspective: tan angle)
  float center_y_ = 0.0f;
  float near_ = 0.0f, far_ = 1.0f;
};

}  // namespace hs
