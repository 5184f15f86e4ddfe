// The one conversion from VkResult to hs::Error: every Vulkan call that can fail goes through
// HS_VK_CHECK, which returns on success and throws otherwise (never asserts, never aborts). The C
// API turns the exception into a status; the backend turns a lost device into a CPU fallback.
#pragma once

#include "vulkan/vulkan_loader.h"

#include <string>

#include "core/error.h"
#include "backend/backend.h"

namespace hs::vk {

const char* result_name(VkResult result);

// Throws for any result other than VK_SUCCESS: OutOfMemory for host/device/pool memory,
// DeviceLostError for VK_ERROR_DEVICE_LOST, Unsupported for missing drivers, features and
// extensions, Internal otherwise. `call` names the call in the message.
void check(VkResult result, const char* call);

#define HS_VK_CHECK(call) ::hs::vk::check((call), #call)

// Faults injected for the tests, read from $HS_VULKAN_FAULT on every use: "device-lost" makes
// queue submissions report VK_ERROR_DEVICE_LOST; "out-of-device-memory" makes device-local
// allocations report VK_ERROR_OUT_OF_DEVICE_MEMORY, and "out-of-device-memory:<text>" only those
// of buffers whose name contains <text>; "unmapped-device-memory" leaves device-local buffers
// unmapped even where they are host-visible, so uploads and readbacks take the staging path of
// discrete GPUs (tested on lavapipe, whose memory is all host-visible); "loops-cut" makes every
// pass read back as if the driver had ended its shader loops early. Unset in normal use.
bool fault_injected(const char* fault, const std::string& subject = std::string());

}  // namespace hs::vk
