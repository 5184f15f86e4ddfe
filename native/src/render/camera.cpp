#include "render/camera.h"

#include <cmath>

#include <glm/matrix.hpp>

#include "core/error.h"

namespace hs::render {

RasterProjection camera_projection(const Camera& c, int width, int height) {
  if (width < 1 || height < 1) fail(Status::InvalidArgument, "camera: image size must be positive");
  if (!(c.clip_start > 0.0f && c.clip_end > c.clip_start && std::isfinite(c.clip_end)))
    fail(Status::InvalidArgument, "camera: need 0 < clip_start < clip_end");
  if (!(std::fabs(glm::determinant(glm::mat3(c.camera_to_world))) > 1e-12f))
    fail(Status::InvalidArgument, "camera: camera_to_world is singular");
  // Sensor fit: AUTO fits the larger image dimension to sensor_width (Blender's rule).
  bool horizontal = c.sensor_fit == SensorFit::Horizontal ||
                    (c.sensor_fit == SensorFit::Auto && width >= height);
  const float sensor = c.sensor_fit == SensorFit::Vertical ? c.sensor_height_mm : c.sensor_width_mm;
  const float viewfac = horizontal ? float(width) : float(height);
  RasterProjection r;
  r.world_to_view = glm::inverse(c.camera_to_world);
  r.width = width;
  r.height = height;
  r.flip_y = true;
  r.near_z = c.clip_start;
  r.far_z = c.clip_end;
  if (c.type == CameraType::Perspective) {
    if (!(c.lens_mm > 0.0f && sensor > 0.0f)) fail(Status::InvalidArgument, "camera: lens and sensor must be positive");
    r.perspective = true;
    r.scale_x = r.scale_y = c.lens_mm / sensor * viewfac;  // pixels per unit of tan
  } else {
    if (!(c.ortho_scale > 0.0f)) fail(Status::InvalidArgument, "camera: ortho_scale must be positive");
    r.perspective = false;
    r.scale_x = r.scale_y = viewfac / c.ortho_scale;  // pixels per metre
  }
  // The view axis lands at the image centre minus the shift (shift moves the view, not the scene).
  r.offset_x = 0.5f * float(width) - c.shift_x * viewfac;
  r.offset_y = 0.5f * float(height) - c.shift_y * viewfac;
  return r;
}

}  // namespace hs::render
