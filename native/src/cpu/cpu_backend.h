// The CPU backend: the reference implementation of every shadow method's passes and of the camera
// view, parallel with oneTBB. The Vulkan backend mirrors these passes one to one (same names from
// the method plan, same texel math).
#pragma once

#include <atomic>
#include <memory>
#include <vector>

#include "backend/backend.h"
#include "core/light_view.h"
#include "core/scene.h"
#include "core/settings.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

class TileScratch;
class TileWork;
class SegmentRaster;

// Builds one light's visibility map. Throws hs::Error on bad settings, an empty scene, a light
// inside the hair, a memory limit, or cancellation. Deterministic for any thread count.
// `scratch` keeps the per-thread tile buffers between builds (a temporary one if null).
VisibilityMap build_visibility(const BuildRequest& request, TileScratch* scratch = nullptr);

// How the camera view evaluates its fragments. Scalar resolves per-map and per-light constants once
// per frame and shades one record at a time; Reference evaluates each fragment through the maps' own
// lookups (what the tests hold Scalar to, bit for bit). Fast shades the records a vector at a time
// (cpu/camera_resolve_simd.h), exp and pow in vector form (their error bounded by tests), and is
// Scalar where the CPU has no SIMD target; FastLibm is Fast with libm's exp and pow per lane, Scalar
// bit for bit (for tests).
enum class CameraResolve { Fast, FastLibm, Scalar, Reference };

// What the camera view keeps from frame to frame (cpu/camera_view.cpp): its full-size buffers, so
// that a frame touches no fresh pages, and the last frame's eye-space work (the meshes' raster, the
// hair fragments' weights), which a frame with the same CameraFrame::eye_key reuses.
class CameraViewState;
struct CameraViewStateDeleter {
  void operator()(CameraViewState* state) const;
};
using CameraViewStatePtr = std::unique_ptr<CameraViewState, CameraViewStateDeleter>;
CameraViewStatePtr make_camera_view_state();

// The camera view on the CPU (cpu/camera_view.cpp): see Backend::camera_view. `state`: kept by the
// caller between frames (a temporary one if null).
void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out,
                 TileScratch* scratch = nullptr, CameraResolve resolve = CameraResolve::Fast,
                 CameraViewState* state = nullptr);

// What a build runs in each tile once the method's passes have finished its texels: the camera
// view's resolve, which needs the wide fragments (opacity, segment, position along it).
struct TileAfter {
  TileWork* work = nullptr;
  const char* name = nullptr;  // its stage in the stats
  bool wide = false;
};

// The passes of `method` over `raster`, one task per tile with the tile rasterized once, filling
// `map`'s per-texel data and stats (the camera view reuses them for eye-space clustering and the
// sorted reference).
void run_method_tiles(const SegmentRaster& raster, Method method, const Settings& settings, uint64_t budget_bytes,
                      const std::atomic<bool>* cancel, TileScratch& scratch, VisibilityMap& map,
                      const TileAfter& after = {});

// Meshes' opaque depth per light-view texel (nearest surface + `bias`; 3e38 where none).
std::vector<float> mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias);

class CpuBackend final : public Backend {
 public:
  CpuBackend();
  ~CpuBackend() override;
  const char* name() const override { return "cpu"; }
  VisibilityMap build_visibility(const BuildRequest& request) override;
  void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) override;

 private:
  std::unique_ptr<TileScratch> scratch_;  // tile buffers reused by every build and frame
  CameraViewStatePtr camera_;             // the camera view's buffers and eye work, frame to frame
};

}  // namespace hs::cpu
