// The CPU backend: the reference implementation of every shadow method's passes and of the camera
// view, parallel with oneTBB. The Vulkan backend mirrors these passes one to one (same names from
// the method plan, same texel math).
#pragma once

#include <atomic>
#include <vector>

#include "backend/backend.h"
#include "core/light_view.h"
#include "core/scene.h"
#include "core/settings.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

// Builds one light's visibility map. Throws hs::Error on bad settings, an empty scene, a light
// inside the hair, a memory limit, or cancellation. Deterministic for any thread count.
VisibilityMap build_visibility(const BuildRequest& request);

// The camera view on the CPU (cpu/camera_view.cpp): see Backend::camera_view.
void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out);

class PassRunner;
// The passes of `method` over the runner's raster, filling `map`'s per-texel data and stats
// (the camera view reuses them for eye-space clustering and the sorted reference).
void run_method_passes(PassRunner& run, Method method, const Settings& settings, uint64_t budget_bytes,
                       VisibilityMap& map);

// Meshes' opaque depth per light-view texel (nearest surface + `bias`; 3e38 where none).
std::vector<float> mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias);

class CpuBackend final : public Backend {
 public:
  const char* name() const override { return "cpu"; }
  VisibilityMap build_visibility(const BuildRequest& request) override { return cpu::build_visibility(request); }
  void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) override {
    cpu::camera_view(frame, cancel, out);
  }
};

}  // namespace hs::cpu
