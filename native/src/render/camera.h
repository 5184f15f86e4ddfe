// Blender's camera model as a raster projection, following BKE_camera_params_compute_viewplane:
// the sensor fit picks the dimension the sensor spans, shift is in units of that dimension, and
// depth is normalised between clip_start and clip_end. Rows run top to bottom (image order).
#pragma once

#include <glm/vec3.hpp>

#include "core/projection.h"
#include "core/scene.h"

namespace hs::render {

// Throws hs::Error(InvalidArgument) for a degenerate camera (lens, sensor, clip, scale).
RasterProjection camera_projection(const Camera& camera, int width, int height);

inline glm::vec3 camera_position(const Camera& camera) { return glm::vec3(camera.camera_to_world[3]); }

}  // namespace hs::render
