// The CPU backend: the reference implementation of every shadow method's passes, parallel with
// oneTBB. The Vulkan backend mirrors these passes one to one (same names, same texel math).
#pragma once

#include <atomic>
#include <vector>

#include "core/light_view.h"
#include "core/scene.h"
#include "core/settings.h"
#include "core/strands.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

struct BuildRequest {
  std::vector<const Strands*> hair;         // the shadow casters, already validated
  std::vector<const Mesh*> meshes;          // opaque casters: V = 0 behind them in every method
  Light light;
  Settings settings;
  Method method = Method::Dc;
  const std::atomic<bool>* cancel = nullptr;  // checked between tiles; throws Status::Cancelled
};

// Builds one light's visibility map. Throws hs::Error on bad settings, an empty scene, a light
// inside the hair, a memory limit, or cancellation. Deterministic for any thread count.
VisibilityMap build_visibility(const BuildRequest& request);

class PassRunner;
// The passes of `method` over the runner's raster, filling `map`'s per-texel data and stats
// (the camera view reuses them for eye-space clustering and the sorted reference).
void run_method_passes(PassRunner& run, Method method, const Settings& settings, uint64_t budget_bytes,
                       VisibilityMap& map);

// What both backends derive from a request before any pass: the settings with the light's
// overrides applied and validated, the light view's resolution and the memory limit, after the
// casters are checked. Throws InvalidArgument like build_visibility.
struct PreparedRequest {
  Settings settings;
  int resolution = 0;
  uint64_t memory_limit = 0;  // bytes
};
PreparedRequest prepare_request(const BuildRequest& request);
// The light view fitted to the request's hair casters.
LightView fit_light_view(const BuildRequest& request, int resolution);

// Refuses (OutOfMemory, naming `what`) a buffer of `bytes` over `limit`; both backends use it.
void check_memory(uint64_t bytes, uint64_t limit, const char* what);
// Meshes' opaque depth per light-view texel (nearest surface + `bias`; 3e38 where none).
std::vector<float> mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias);

// Hair whose every segment has zero length casts nothing: refused (InvalidArgument) like an empty
// scene rather than built into a map that silently shadows nothing. Both backends call it.
void check_casters(const std::vector<const Strands*>& hair);

// Checks every range of `settings` (shared with the API and CLI). Throws InvalidArgument.
void validate_settings(const Settings& settings);

}  // namespace hs::cpu
