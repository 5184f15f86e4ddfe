// The backend that visibility maps are built with, chosen by name, for C++ callers such as the CLI
// (bench --backend). The C API implements the same policy in api/hairshadow_api.cpp
// (hsContextCreate, hsBuildVisibility). Header-only, and it compiles with or without the Vulkan
// backend (HS_HAVE_VULKAN is a public definition of hs_core).
//   "cpu"     the CPU reference
//   "vulkan"  Vulkan on any device, lavapipe included; throws hs::Error(Unsupported) when the
//             backend is not built in, or when there is no loader, driver or usable device
//   "auto"    a discrete or integrated GPU through Vulkan, else the CPU (one line on stderr, once
//             per process, says why)
// A device lost during a build moves the backend to the CPU for good, with a line on stderr; the
// build that lost it is redone on the CPU. render() runs a whole frame: shadow maps and the camera
// view on this backend; where the device cannot run the camera view (too few storage-buffer
// bindings, or a driver loop limit the frame would exceed) that part runs on the CPU, said once
// per process on stderr and in RenderOutput::camera_backend.
#pragma once

#include <atomic>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>

#include "core/error.h"
#include "cpu/cpu_backend.h"
#include "render/camera_frame.h"
#include "render/renderer.h"
#include "shadow/visibility_map.h"
#if HS_HAVE_VULKAN
#include "vulkan/device_lost_error.h"
#include "vulkan/vulkan_backend.h"
#endif

namespace hs {

class ShadowBackend {
 public:
  // Throws InvalidArgument for an unknown name, Unsupported as described above.
  explicit ShadowBackend(const std::string& name) {
    if (name != "cpu" && name != "vulkan" && name != "auto")
      fail(Status::InvalidArgument, "unknown backend '" + name + "' (valid: cpu, vulkan, auto)");
#if HS_HAVE_VULKAN
    if (name != "cpu") vulkan_ = vk::create_backend_for(name);
#else
    if (name == "vulkan")
      fail(Status::Unsupported, "the Vulkan backend is not built into this library; use \"cpu\" or \"auto\"");
#endif
  }

  // "cpu" or "vulkan": a static string.
  const char* name() const {
#if HS_HAVE_VULKAN
    if (vulkan_) return "vulkan";
#endif
    return "cpu";
  }

  // cpu::build_visibility on the chosen backend; the same checks, errors and map layout.
  VisibilityMap build(const cpu::BuildRequest& request) {
#if HS_HAVE_VULKAN
    if (vulkan_) {
      try {
        return vulkan_->build_visibility(request);
      } catch (const vk::DeviceLostError& e) {
        std::fprintf(stderr, "hairshadow: %s; continuing on the CPU backend\n", e.what());
        vulkan_.reset();
      }
    }
#endif
    return cpu::build_visibility(request);
  }

  // render::render with this backend's shadow builds and camera passes.
  render::RenderOutput render(const Scene& scene, const RenderSettings& render_settings, const Settings& settings,
                              const std::atomic<bool>* cancel = nullptr) {
    const render::ShadowBuilder shadow = [this](const cpu::BuildRequest& r) { return build(r); };
    const render::CameraPasses camera = [this](const render::CameraFrame& f, const std::atomic<bool>* c,
                                               render::RenderOutput& out) {
#if HS_HAVE_VULKAN
      if (vulkan_) {
        const size_t timings = out.timings.size();
        try {
          vulkan_->camera_passes(f, c, out);
          return;
        } catch (const vk::DeviceLostError& e) {
          std::fprintf(stderr, "hairshadow: %s; continuing on the CPU backend\n", e.what());
          vulkan_.reset();
        } catch (const Error& e) {
          if (e.status() != Status::Unsupported) throw;
          static std::once_flag once;
          std::call_once(once, [&] { std::fprintf(stderr, "hairshadow: the camera view runs on the CPU: %s\n", e.what()); });
        }
        out.timings.resize(timings);
      }
#endif
      render::cpu_camera_passes(f, c, out);
    };
#if HS_HAVE_VULKAN
    // Maps stay on the device for the frame's camera view, and are freed after it.
    // (A device lost mid-frame resets vulkan_; the guard then has nothing to free.)
    struct Frame {
      std::unique_ptr<vk::VulkanBackend>& backend;
      explicit Frame(std::unique_ptr<vk::VulkanBackend>& b) : backend(b) {
        if (backend) backend->begin_frame();
      }
      ~Frame() {
        if (backend) backend->end_frame();
      }
    } frame(vulkan_);
#endif
    return render::render(scene, render_settings, settings, cancel, shadow, camera);
  }

 private:
#if HS_HAVE_VULKAN
  std::unique_ptr<vk::VulkanBackend> vulkan_;
#endif
};

}  // namespace hs
