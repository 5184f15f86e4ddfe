#include "vulkan/vulkan_check.h"

#include <cstdlib>

namespace hs::vk {

const char* result_name(VkResult result) {
  switch (result) {
#define HS_VK_RESULT(r) \
  case r: return #r;
    HS_VK_RESULT(VK_SUCCESS)
    HS_VK_RESULT(VK_NOT_READY)
    HS_VK_RESULT(VK_TIMEOUT)
    HS_VK_RESULT(VK_EVENT_SET)
    HS_VK_RESULT(VK_EVENT_RESET)
    HS_VK_RESULT(VK_INCOMPLETE)
    HS_VK_RESULT(VK_ERROR_OUT_OF_HOST_MEMORY)
    HS_VK_RESULT(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    HS_VK_RESULT(VK_ERROR_INITIALIZATION_FAILED)
    HS_VK_RESULT(VK_ERROR_DEVICE_LOST)
    HS_VK_RESULT(VK_ERROR_MEMORY_MAP_FAILED)
    HS_VK_RESULT(VK_ERROR_LAYER_NOT_PRESENT)
    HS_VK_RESULT(VK_ERROR_EXTENSION_NOT_PRESENT)
    HS_VK_RESULT(VK_ERROR_FEATURE_NOT_PRESENT)
    HS_VK_RESULT(VK_ERROR_INCOMPATIBLE_DRIVER)
    HS_VK_RESULT(VK_ERROR_TOO_MANY_OBJECTS)
    HS_VK_RESULT(VK_ERROR_FORMAT_NOT_SUPPORTED)
    HS_VK_RESULT(VK_ERROR_FRAGMENTED_POOL)
    HS_VK_RESULT(VK_ERROR_UNKNOWN)
    HS_VK_RESULT(VK_ERROR_OUT_OF_POOL_MEMORY)
    HS_VK_RESULT(VK_ERROR_FRAGMENTATION)
#undef HS_VK_RESULT
    default: return "VkResult (unnamed)";
  }
}

void check(VkResult result, const char* call) {
  if (result == VK_SUCCESS) return;
  // "fn.vkCreateBuffer(device, &info, ...)" -> "vkCreateBuffer"
  std::string name = call;
  const size_t open = name.find('(');
  if (open != std::string::npos) name.resize(open);
  const size_t dot = name.find_last_of(".>");
  if (dot != std::string::npos) name = name.substr(dot + 1);
  const std::string message =
      "Vulkan: " + name + " failed with " + result_name(result) + " (" + std::to_string(int(result)) + ")";
  switch (result) {
    case VK_ERROR_OUT_OF_HOST_MEMORY:
    case VK_ERROR_OUT_OF_DEVICE_MEMORY:
    case VK_ERROR_OUT_OF_POOL_MEMORY:
    case VK_ERROR_FRAGMENTED_POOL:
    case VK_ERROR_FRAGMENTATION:
    case VK_ERROR_TOO_MANY_OBJECTS: fail(Status::OutOfMemory, message);
    case VK_ERROR_DEVICE_LOST: throw DeviceLostError(message + ": the GPU was reset or removed");
    case VK_ERROR_INITIALIZATION_FAILED:
    case VK_ERROR_INCOMPATIBLE_DRIVER:
    case VK_ERROR_LAYER_NOT_PRESENT:
    case VK_ERROR_EXTENSION_NOT_PRESENT:
    case VK_ERROR_FEATURE_NOT_PRESENT: fail(Status::Unsupported, message);
    default: fail(Status::Internal, message);
  }
}

bool fault_injected(const char* fault, const std::string& subject) {
  const char* v = std::getenv("HS_VULKAN_FAULT");
  if (!v) return false;
  const std::string value = v, name = fault;
  if (value == name) return true;
  return value.size() > name.size() + 1 && value.compare(0, name.size() + 1, name + ":") == 0 &&
         subject.find(value.substr(name.size() + 1)) != std::string::npos;
}

}  // namespace hs::vk
