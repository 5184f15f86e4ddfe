// What a backend is asked to build for one light, and the checks every backend makes the same
// way before its first pass (settings, resolution, casters, memory), so both refuse a request
// with the same status and the same words.
#pragma once

#include <atomic>
#include <cstdint>
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/light_view.h"
#include "core/scene.h"
#include "core/settings.h"
#include "core/strands.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"

namespace hs {

struct BuildRequest {
  std::vector<const Strands*> hair;         // the shadow casters, already validated
  std::vector<const Mesh*> meshes;          // opaque casters: V = 0 behind them in every method
  // Points the light view is fitted to besides the casters' (they cast nothing): a view that
  // covers a moving groom's whole path stays fixed while the groom moves inside it.
  std::vector<glm::vec3> fit_points;
  Light light;
  Settings settings;
  Method method = Method::Dc;
  const std::atomic<bool>* cancel = nullptr;  // checked between tiles; throws Status::Cancelled
};

// What both backends derive from a request before any pass: the settings with the light's
// overrides applied and validated, the light view's resolution and the memory limit, after the
// casters are checked. Throws InvalidArgument like a build.
struct PreparedRequest {
  Settings settings;
  int resolution = 0;
  uint64_t memory_limit = 0;  // bytes
};
PreparedRequest prepare_request(const BuildRequest& request);
// A map of the request's method and resolution before any pass, built by `backend` ("cpu",
// "vulkan"); the backend fills its view, layout, data and stats.
VisibilityMap start_map(const BuildRequest& request, const PreparedRequest& prepared, const char* backend);
// The light view fitted to the request's hair casters and its fit_points.
LightView fit_light_view(const BuildRequest& request, int resolution);

// Refuses (OutOfMemory, naming `what`) a buffer of `bytes` over `limit`.
void check_memory(uint64_t bytes, uint64_t limit, const char* what);

// Hair whose every segment has zero length casts nothing: refused (InvalidArgument) like an empty
// scene rather than built into a map that silently shadows nothing.
void check_casters(const std::vector<const Strands*>& hair);

// Geometry between a perspective light and its near plane still occludes: meshes are clipped only
// at the light itself, this close to it in view depth.
inline float light_mesh_clip_z(float far_z) { return 1e-6f * std::max(1.0f, std::fabs(far_z)); }

}  // namespace hs
