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
};

// Checks a RenderSettings' ranges (InvalidArgument naming the field).
void validate_render_settings(const RenderSettings& render);

// One frame on `backend`: a visibility map per light, then the camera view, in one backend frame
// (FrameScope), so maps may stay resident for the camera view. Throws hs::Error for an empty
// scene, a missing camera, bad settings, a memory limit or cancellation.
RenderOutput render(const Scene& scene, const RenderSettings& render, const Settings& settings, Backend& backend,
                    const std::atomic<bool>* cancel = nullptr);

}  // namespace hs::render
