// What the camera passes of one frame start from, prepared on the host by render() for either
// backend: the lights' visibility maps, the camera, and the meshes and hair it sees. The CPU
// backend runs the camera passes in renderer.cpp (cpu_camera_passes), the Vulkan backend in
// vulkan/camera_view.cpp; both fill the same RenderOutput images.
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "core/projection.h"
#include "core/scene.h"
#include "core/settings.h"
#include "core/strands.h"
#include "render/shading.h"
#include "shadow/visibility_map.h"

namespace hs::render {

struct RenderOutput;

struct CameraFrame {
  const Scene* scene = nullptr;
  const RenderSettings* render = nullptr;
  const Settings* settings = nullptr;
  uint64_t memory_limit = 0;
  const std::vector<VisibilityMap>* maps = nullptr;  // per light; an empty map (resolution 0) = V of 1

  RasterProjection camera;  // width x height, row 0 at the top
  glm::vec3 eye_position{0.0f};
  glm::vec3 view_direction{0.0f, 0.0f, -1.0f};
  Method oit = Method::DcFused;  // dc-fused ("clustered"), exact ("sorted"), or any method (C API)

  // Meshes the camera sees, concatenated. Each backend rasterizes them into the camera raster
  // ("meshes"): per pixel the nearest surface, whose depth also hides the hair behind it.
  std::vector<glm::vec3> mesh_positions, mesh_normals, mesh_colors;  // per vertex; zero normal = flat
  std::vector<uint32_t> mesh_indices;

  // Camera-visible hair (radius and opacity with the material applied), each point's object in
  // their concatenation, and per-object shading. Each backend projects and bins the hair into the
  // camera raster itself ("hair setup" on the CPU, the setup passes on the device); fragments
  // behind a mesh are dropped.
  std::vector<const Strands*> hair;
  std::vector<uint32_t> point_object;
  std::vector<HairShading> hair_shading;

  size_t pixel_count() const { return size_t(camera.width) * size_t(camera.height); }
};

// The CPU's camera passes: mesh shading, the eye-space passes, resolve and composite. Fills
// out.rgba, depth, hair_alpha, visibility, camera_stats and appends to out.timings.
void cpu_camera_passes(const CameraFrame& frame, const std::atomic<bool>* cancel, RenderOutput& out);

}  // namespace hs::render
