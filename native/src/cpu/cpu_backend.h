// The CPU backend: the reference implementation of every shadow method's passes and of the camera
// view, parallel with oneTBB. The Vulkan backend mirrors these passes one to one (same names from
// the method plan, same texel math).
#pragma once

#include <algorithm>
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

// What a backend keeps of its light views from frame to frame (cpu_backend.cpp): each light's
// fitted view with its projected strands and tile lists, and the meshes' opaque depth in a view,
// for a later build whose inputs are the same (compared exactly, byte for byte).
class KeptLightSetups;
struct KeptLightSetupsDeleter {
  void operator()(KeptLightSetups* kept) const;
};
using KeptLightSetupsPtr = std::unique_ptr<KeptLightSetups, KeptLightSetupsDeleter>;
KeptLightSetupsPtr make_kept_light_setups();
// Bytes held now.
uint64_t kept_bytes(const KeptLightSetups& kept);

// Builds one light's visibility map. Throws hs::Error on bad settings, an empty scene, a light
// inside the hair, a memory limit, or cancellation. Deterministic for any thread count.
// `scratch` keeps the per-thread tile buffers between builds (a temporary one if null); `kept`,
// if given, the light setups (a build that finds its own there names its stages "setup (kept)",
// "mesh depth (kept)"; the map is the same to the bit).
// `held_beside`: bytes the caller holds besides `kept` (its camera view's state), which the build's
// buffers leave room for within memory_limit_mb.
VisibilityMap build_visibility(const BuildRequest& request, TileScratch* scratch = nullptr,
                               KeptLightSetups* kept = nullptr, uint64_t held_beside = 0);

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
// Bytes its buffers and kept eye work hold now.
uint64_t camera_view_state_bytes(const CameraViewState& state);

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

// Meshes' opaque depth per light-view texel (nearest surface + `bias`; kNoOccluderDepth where none).
void mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias, LargeVector<float>& out);

class CpuBackend final : public Backend {
 public:
  CpuBackend();
  ~CpuBackend() override;
  const char* name() const override { return "cpu"; }
  VisibilityMap build_visibility(const BuildRequest& request) override;
  void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) override;
  // Builds inside frames keep their light setups for the next frame's (the builds outside any
  // frame, `bench`'s, start from nothing each).
  void begin_frame() override { ++frames_open_; }
  void end_frame() override { frames_open_ = std::max(0, frames_open_ - 1); }
  void forget_kept() override;
  // Bytes the kept light setups hold now (tests; the camera view and builds count them).
  uint64_t kept_setup_bytes() const { return kept_bytes(*kept_); }

 private:
  int frames_open_ = 0;
  KeptLightSetupsPtr kept_;               // light setups, frame to frame
  std::unique_ptr<TileScratch> scratch_;  // tile buffers reused by every build and frame
  CameraViewStatePtr camera_;             // the camera view's buffers and eye work, frame to frame
};

}  // namespace hs::cpu
