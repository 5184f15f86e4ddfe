#include "core/light_view.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"
#include "projection_shared.h"

namespace hs {
namespace {

bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// A right-handed basis whose -Z looks along `forward`.
glm::mat4 look_along(const glm::vec3& eye, const glm::vec3& forward) {
  const glm::vec3 f = glm::normalize(forward);
  const glm::vec3 helper = std::fabs(f.z) < 0.9f ? glm::vec3(0, 0, 1) : glm::vec3(0, 1, 0);
  return glm::lookAt(eye, eye + f, helper);
}

// Margin around the fitted window and depth range: strands keep their prefilter footprint on
// the map, and the nearest and farthest fragments stay strictly inside (0, 1).
constexpr float kWindowMargin = 0.03f;
constexpr float kDepthMargin = 0.01f;

}  // namespace

LightView LightView::fit(const Light& light, const std::vector<glm::vec3>& points, int resolution) {
  if (points.empty()) fail(Status::InvalidArgument, "light view: there are no shadow casters (empty scene)");
  if (resolution <= 0) fail(Status::InvalidArgument, "light view: resolution must be positive");
  LightView v;
  v.resolution_ = resolution;
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const glm::vec3& p : points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::vec3 centre = 0.5f * (lo + hi);
  const float extent = std::max(glm::length(hi - lo), 1e-6f);

  if (light.type == LightType::Sun) {
    if (!finite3(light.direction) || glm::length(light.direction) < 1e-12f)
      fail(Status::InvalidArgument, "light view: sun direction must be a finite non-zero vector");
    v.perspective_ = false;
    v.view_ = look_along(centre - light.direction * extent, light.direction);
  } else {
    if (!finite3(light.position)) fail(Status::InvalidArgument, "light view: light position must be finite");
    const glm::vec3 axis = centre - light.position;
    if (glm::length(axis) < 1e-6f * extent)
      fail(Status::InvalidArgument, "light view: the light sits at the centre of the hair; a single perspective "
                                    "view cannot see casters on every side (move the light outside the hair)");
    v.perspective_ = true;
    v.view_ = look_along(light.position, axis);
  }

  // Fit the window and depth range in light space.
  float min_x = std::numeric_limits<float>::max(), max_x = -min_x, min_y = min_x, max_y = -min_x;
  float min_z = min_x, max_z = -min_x;
  for (const glm::vec3& p : points) {
    const glm::vec4 q = v.view_ * glm::vec4(p, 1.0f);
    const float z = -q.z;  // distance along the light axis
    float x = q.x, y = q.y;
    if (v.perspective_) {
      if (z <= 1e-4f * extent)
        fail(Status::InvalidArgument,
             "light view: the light is inside the hair (some casters are beside or behind it); a perspective "
             "view cannot cover them. Move the light outside the hair or use a sun light");
      x /= z;
      y /= z;
    }
    min_x = std::min(min_x, x), max_x = std::max(max_x, x);
    min_y = std::min(min_y, y), max_y = std::max(max_y, y);
    min_z = std::min(min_z, z), max_z = std::max(max_z, z);
  }
  if (v.perspective_) {
    const float max_tan = std::max({std::fabs(min_x), std::fabs(max_x), std::fabs(min_y), std::fabs(max_y)});
    if (max_tan > std::tan(glm::radians(80.0f)))
      fail(Status::InvalidArgument, "light view: the hair spans more than 160 degrees as seen from the light; the "
                                    "light is too close to (or inside) the hair");
  }
  const float half = 0.5f * std::max({max_x - min_x, max_y - min_y, 1e-9f}) * (1.0f + 2.0f * kWindowMargin);
  v.center_x_ = 0.5f * (min_x + max_x);
  v.center_y_ = 0.5f * (min_y + max_y);
  v.scale_ = 0.5f * float(resolution) / half;
  // The margin has a floor relative to the scene size: a flat sheet of hair (zero depth span) must
  // still get a depth range that float can resolve.
  const float depth_margin = std::max(kDepthMargin * (max_z - min_z), 1e-3f * extent);
  v.near_ = min_z - depth_margin;
  v.far_ = max_z + depth_margin;
  if (v.perspective_) v.near_ = std::max(v.near_, 0.5f * min_z);
  return v;
}

LightSample LightView::project(const glm::vec3& p) const {
  const glm::vec4 s = raster::light_sample(raster::world_to_view(view_, p), perspective_, scale_, center_x_, center_y_,
                                           resolution_, near_, far_);
  return {s.x, s.y, s.z, s.w};
}

RasterProjection LightView::raster_projection() const {
  RasterProjection r;
  r.world_to_view = view_;
  r.perspective = perspective_;
  r.scale_x = r.scale_y = scale_;
  r.offset_x = 0.5f * float(resolution_) - center_x_ * scale_;
  r.offset_y = 0.5f * float(resolution_) - center_y_ * scale_;
  r.near_z = near_;
  r.far_z = far_;
  r.width = r.height = resolution_;
  return r;
}

std::string LightView::describe() const {
  std::ostringstream o;
  o << (perspective_ ? "perspective" : "orthographic") << " " << resolution_ << "x" << resolution_ << ", depth "
    << near_ << ".." << far_;
  return o.str();
}

}  // namespace hs
