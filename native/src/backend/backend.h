// The one interface a frame is computed through. Each backend builds light-view visibility maps
// and runs the camera view; cpu/ (the reference) and vulkan/ implement it, select/ picks one by
// name and wraps a device backend with the CPU as its fallback, and render/ orchestrates a frame
// over a Backend& without knowing which it is.
//
// Data flows one way: scene -> light views (build_visibility, per light) -> camera view
// (camera_view, reading those maps) -> images.
#pragma once

#include <atomic>
#include <functional>
#include <string>

#include "backend/build_request.h"
#include "core/error.h"
#include "backend/camera_frame.h"
#include "shadow/visibility_map.h"

namespace hs {

// Where a backend's notices go: things the caller should know that are not errors (a fallback to
// the CPU, a device lost and replaced). The C API and the CLI take select/'s default,
// stderr_notices(): each distinct message once per process on stderr.
using NoticeSink = std::function<void(const std::string& message)>;

// What a device backend throws when its device is lost (driver reset, hang, removal): that backend
// is unusable from then on, and the work can be redone on another (select/ redoes it on the CPU).
class DeviceLostError : public Error {
 public:
  explicit DeviceLostError(const std::string& message) : Error(Status::Unsupported, message) {}
};

class Backend {
 public:
  virtual ~Backend() = default;

  // "cpu" or "vulkan" (a static string): what runs the next build.
  virtual const char* name() const = 0;

  // One light's visibility map. Every backend makes the same checks and raises the same errors
  // (prepare_request), fills the same VisibilityMap layout and names its passes after the method
  // plan (shadow/method_plan.h). Throws hs::Error; Status::Cancelled when request.cancel is set.
  virtual VisibilityMap build_visibility(const BuildRequest& request) = 0;
  // Whether build_visibility runs `method` here; where not, it throws Status::Unsupported naming
  // it (the Vulkan backend and the literature's baselines it lacks: avsm, moments, fom).
  virtual bool supports(Method method) const { return (void)method, true; }

  // The camera view: mesh shading, the eye-space passes of frame.oit, resolve and composite, into
  // out.rgba, depth, hair_alpha, visibility, camera_stats and camera_backend, appending to
  // out.timings. Throws hs::Error; Unsupported where this backend cannot run this frame's camera
  // view (the caller may run it on another backend).
  virtual void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) = 0;

  // A frame: the maps built between begin_frame() and end_frame() may stay resident in the
  // backend (VisibilityMap::residency) for the frame's camera view. end_frame() frees them.
  virtual void begin_frame() {}
  virtual void end_frame() {}
  // Drops what frames keep for later frames' work (the CPU's light setups: views, projected strands,
  // tile lists, the meshes' light depth), not the memory reused: the next frame costs what a frame
  // whose hair, meshes and lights all moved does (`render --forget-kept`).
  virtual void forget_kept() {}
};

// Holds a backend in a frame for the life of the scope.
class FrameScope {
 public:
  explicit FrameScope(Backend& backend) : backend_(backend) { backend_.begin_frame(); }
  ~FrameScope() { backend_.end_frame(); }
  FrameScope(const FrameScope&) = delete;
  FrameScope& operator=(const FrameScope&) = delete;

 private:
  Backend& backend_;
};

}  // namespace hs
