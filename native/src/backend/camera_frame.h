// What the camera view of one frame starts from, prepared on the host by render::render for any
// backend (the lights' visibility maps, the camera, and the meshes and hair it sees), and the
// images a backend's camera view fills (CameraImages).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "backend/shading.h"
#include "core/projection.h"
#include "core/scene.h"
#include "core/settings.h"
#include "core/strands.h"
#include "shadow/visibility_map.h"

namespace hs {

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

  // Nonzero: a hash of everything the eye-space work depends on (camera, image size, the camera-
  // visible hair and meshes, the eye-space settings), none of the lights. A backend that kept the
  // eye work of a frame with the same key may reuse it and rerun only what the lights change.
  uint64_t eye_key = 0;

  size_t pixel_count() const { return size_t(camera.width) * size_t(camera.height); }
};

struct RenderTiming {
  std::string name;
  double ms = 0.0;
};

// The camera view's images and what it measured. render::RenderOutput extends it with the frame's
// shadow builds.
struct CameraImages {
  int width = 0, height = 0;
  // Frame-size images in reused storage (core/large_blocks.h): a frame's images take the blocks the
  // frame before released, not fresh pages (33 MB of rgba at 1080p).
  LargeVector<float> rgba;        // linear, premultiplied, 4 floats per pixel, row 0 at the top
  LargeVector<float> depth;       // camera distance of the visible surface; kEmptyZ where nothing
  LargeVector<float> hair_alpha;  // hair coverage in front of any mesh
  LargeVector<float> visibility;  // light-weighted V at the visible surface; 1 = unshadowed
  std::vector<RenderTiming> timings;
  BuildStats camera_stats;        // the camera passes (eye-space passes, resolve; the device's setup)
  std::string camera_backend = "cpu";  // what ran the camera passes: "cpu" or "vulkan"
  bool eye_reused = false;  // the eye-space work was the frame before's (CameraFrame::eye_key)
};

}  // namespace hs
