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
// build that lost it is redone on the CPU.
#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "core/error.h"
#include "cpu/cpu_backend.h"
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

 private:
#if HS_HAVE_VULKAN
  std::unique_ptr<vk::VulkanBackend> vulkan_;
#endif
};

}  // namespace hs
