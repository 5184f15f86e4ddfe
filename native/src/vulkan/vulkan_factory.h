// How the Vulkan backend is created by those that only choose a backend (select/): no Vulkan
// headers here.
#pragma once

#include <memory>

#include "backend/backend.h"

namespace hs::vk {

// `gpu_only`: a discrete or integrated GPU ("auto"); otherwise any device, CPU implementations such
// as lavapipe included ("vulkan"). Throws hs::Error(Unsupported) naming what is missing: the
// loader, a driver, or a suitable device.
std::unique_ptr<Backend> create_vulkan_backend(bool gpu_only);

}  // namespace hs::vk
