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
#include <functional>
#include <string>
#include <vector>

#include "core/scene.h"
#include "core/settings.h"
#include "cpu/cpu_backend.h"
#include "shadow/visibility_map.h"

namespace hs::render {

struct RenderTiming {
  std::string name;
  double ms = 0.0;
};

struct RenderOutput {
  int width = 0, height = 0;
  std::vector<float> rgba;        // linear, premultiplied, 4 floats per pixel, row 0 at the top
  std::vector<float> depth;       // camera distance of the visible surface; kNoDepth where nothing
  std::vector<float> hair_alpha;  // hair coverage in front of any mesh
  std::vector<float> visibility;  // light-weighted V at the visible surface; 1 = unshadowed
  std::vector<RenderTiming> timings;
  double shadow_ms = 0.0;         // all lights' visibility maps
  double camera_ms = 0.0;         // everything after them
  std::vector<BuildStats> shadow_stats;
  BuildStats camera_stats;        // the camera passes (eye-space passes, resolve; the device's setup)
  std::string camera_backend = "cpu";  // what ran the camera passes: "cpu" or "vulkan"
};

// Blender's value for "nothing here" in its Z pass.
constexpr float kNoDepth = 1.0e10f;

// Builds a light's visibility map: the backend's build (cpu::build_visibility when empty).
using ShadowBuilder = std::function<VisibilityMap(const cpu::BuildRequest&)>;
// Runs the camera passes on a backend (cpu_camera_passes in camera_frame.h when empty).
struct CameraFrame;
using CameraPasses = std::function<void(const CameraFrame&, const std::atomic<bool>*, RenderOutput&)>;

// Throws hs::Error for an empty scene, a missing camera, bad settings, a memory limit or
// cancellation.
RenderOutput render(const Scene& scene, const RenderSettings& render, const Settings& settings,
                    const std::atomic<bool>* cancel = nullptr, const ShadowBuilder& build_shadow = {},
                    const CameraPasses& camera_passes = {});

}  // namespace hs::render
