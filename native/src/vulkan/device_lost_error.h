// The error a Vulkan build throws when its device is lost (driver reset, hang, removal): the
// backend is unusable from then on and the build can be redone on the CPU. No Vulkan headers here,
// so callers that only choose a backend (vulkan/shadow_backend.h) need none.
#pragma once

#include <string>

#include "core/error.h"

namespace hs::vk {

class DeviceLostError : public Error {
 public:
  explicit DeviceLostError(const std::string& message) : Error(Status::Unsupported, message) {}
};

}  // namespace hs::vk
