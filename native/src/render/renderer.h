// The camera view: self-shadowed hair and meshes as the camera sees them.
//
// Per frame: one visibility map per light (any method, hair and meshes as casters), the meshes
// rasterized and depth-tested, then the hair as filtered lines in the camera raster, blended order-
// independently by running a shadow method's passes *in eye space* (the paper's own suggestion):
// `dc-fused` clusters each pixel's fragments and weights each by its estimated transmittance;
// `exact` sorts them, which is the fully sorted reference. Shading is Kajiya-Kay (diffuse plus a
// primary and a tinted secondary lobe) times each light's V, plus an ambient term.
#pragma once

#include <atomic>
#include <list>
#include <vector>

#include "backend/backend.h"
#include "backend/camera_frame.h"
#include "core/scene.h"
#include "core/settings.h"
#include "shadow/visibility_map.h"

namespace hs::render {

using ::hs::RenderTiming;

// A frame's images (CameraImages) and its shadow builds.
struct RenderOutput : CameraImages {
  double shadow_ms = 0.0;         // all lights' visibility maps
  double camera_ms = 0.0;         // everything after them
  std::vector<BuildStats> shadow_stats;
  std::vector<bool> map_reused;   // per light: its map came from a MapCache, not a new build
};

// Visibility maps kept between frames (incremental frames, the viewport's preview): a map is
// reused while everything it was built from is unchanged: the light's view fields, the settings
// (all but `threads`, which never changes results), the method, and the shadow casters (the
// effective hair of every casting object, radius and opacity with the material applied, and the
// casting meshes, compared by a 64-bit content hash). Entries are matched by content, not light
// index, so removing a light keeps the others' maps. A coarse and a full pass keep separate
// entries (the shadow resolution is part of the key). At most `capacity()` entries stay, the
// least recently used dropped first. Not thread-safe: one caller at a time (the context's lock).
struct MapCache {
  struct Entry {
    Light light;
    Settings settings;
    Method method = Method::Dc;
    uint64_t casters = 0;
    uint64_t last_used = 0;
    VisibilityMap map;
  };
  std::list<Entry> entries;      // a list: the frame holds pointers to entries while others are added
  uint64_t frame = 0;            // frames rendered through this cache
  size_t min_capacity = 4;
  // Bumped by clear() and part of CameraFrame::eye_key: a frame after a clear redoes the camera
  // view's eye-space work too (hsContextDropMaps: the next frame runs every pass).
  uint64_t epoch = 0;
  void clear() { entries.clear(), ++epoch; }
};

// Per-frame choices beyond the scene and the settings (the viewport's coarse pass).
constexpr int kMaxCameraStrandStep = 64;

struct FrameOptions {
  // The camera view draws every n-th strand of each object (strands 0, n, 2n, ...), each n times as
  // wide, so that the hair covers about as much of each pixel with 1/n of the fragments: a coarse
  // frame's camera view costs per fragment, and a thin strand makes a few fragments at any image
  // size. Shadows are cast by every strand whatever n is (the maps are the same as with 1).
  int camera_strand_step = 1;
};

// The content hash of a scene's shadow casters as render() builds them (hair with its material's
// radius and opacity scale applied, meshes with casts_shadow); equal scenes hash equal.
uint64_t caster_hash(const Scene& scene);

// Checks a RenderSettings' ranges (InvalidArgument naming the field).
void validate_render_settings(const RenderSettings& render);

// One frame on `backend`: a visibility map per light, then the camera view, in one backend frame
// (FrameScope), so maps may stay resident for the camera view. Throws hs::Error for an empty
// scene, a missing camera, bad settings, a memory limit or cancellation.
RenderOutput render(const Scene& scene, const RenderSettings& render, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel = nullptr);
// The same frame, taking each light's map from `cache` where its inputs are unchanged and storing
// the maps it builds there. The images are those of render() without a cache: a map's build is
// deterministic, so a reused map is the one a new build would make.
RenderOutput render(const Scene& scene, const RenderSettings& render, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel, MapCache* cache, const FrameOptions& options = {});

}  // namespace hs::render
