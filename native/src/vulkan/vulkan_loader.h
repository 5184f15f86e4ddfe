// The Vulkan loader, opened at run time: the library never links libvulkan, so it loads (and the
// CPU backend works) on machines without Vulkan, and a missing loader is an hs::Error, not a
// failure at load time. Entry points live in tables owned by the objects that loaded them (no
// process-wide function pointers), fetched through vkGetInstanceProcAddr / vkGetDeviceProcAddr.
#pragma once

#ifndef VK_NO_PROTOTYPES
#define VK_NO_PROTOTYPES
#endif
#include <vulkan/vulkan.h>

#include <string>

namespace hs::vk {

// Entry points that need no instance.
#define HS_VK_GLOBAL_FUNCTIONS(X) \
  X(vkCreateInstance)             \
  X(vkEnumerateInstanceVersion)   \
  X(vkEnumerateInstanceExtensionProperties)

// Instance-level entry points.
#define HS_VK_INSTANCE_FUNCTIONS(X)           \
  X(vkDestroyInstance)                        \
  X(vkEnumeratePhysicalDevices)               \
  X(vkGetPhysicalDeviceProperties)            \
  X(vkGetPhysicalDeviceFeatures)              \
  X(vkGetPhysicalDeviceQueueFamilyProperties) \
  X(vkGetPhysicalDeviceMemoryProperties)      \
  X(vkCreateDevice)                           \
  X(vkGetDeviceProcAddr)

// Device-level entry points: everything a compute build records and submits.
#define HS_VK_DEVICE_FUNCTIONS(X)  \
  X(vkDestroyDevice)               \
  X(vkGetDeviceQueue)              \
  X(vkDeviceWaitIdle)              \
  X(vkQueueSubmit)                 \
  X(vkQueueWaitIdle)               \
  X(vkCreateBuffer)                \
  X(vkDestroyBuffer)               \
  X(vkGetBufferMemoryRequirements) \
  X(vkAllocateMemory)              \
  X(vkFreeMemory)                  \
  X(vkBindBufferMemory)            \
  X(vkMapMemory)                   \
  X(vkUnmapMemory)                 \
  X(vkCreateShaderModule)          \
  X(vkDestroyShaderModule)         \
  X(vkCreateDescriptorSetLayout)   \
  X(vkDestroyDescriptorSetLayout)  \
  X(vkCreatePipelineLayout)        \
  X(vkDestroyPipelineLayout)       \
  X(vkCreateComputePipelines)      \
  X(vkDestroyPipeline)             \
  X(vkCreateDescriptorPool)        \
  X(vkDestroyDescriptorPool)       \
  X(vkAllocateDescriptorSets)      \
  X(vkUpdateDescriptorSets)        \
  X(vkCreateCommandPool)           \
  X(vkDestroyCommandPool)          \
  X(vkAllocateCommandBuffers)      \
  X(vkFreeCommandBuffers)          \
  X(vkBeginCommandBuffer)          \
  X(vkEndCommandBuffer)            \
  X(vkResetCommandBuffer)          \
  X(vkCmdBindPipeline)             \
  X(vkCmdBindDescriptorSets)       \
  X(vkCmdPushConstants)            \
  X(vkCmdDispatch)                 \
  X(vkCmdPipelineBarrier)          \
  X(vkCmdCopyBuffer)               \
  X(vkCmdWriteTimestamp)           \
  X(vkCmdResetQueryPool)           \
  X(vkCreateQueryPool)             \
  X(vkDestroyQueryPool)            \
  X(vkGetQueryPoolResults)         \
  X(vkCreateFence)                 \
  X(vkDestroyFence)                \
  X(vkWaitForFences)               \
  X(vkResetFences)

#define HS_VK_DECLARE_POINTER(name) PFN_##name name = nullptr;

struct GlobalFunctions {
  PFN_vkGetInstanceProcAddr vkGetInstanceProcAddr = nullptr;
  HS_VK_GLOBAL_FUNCTIONS(HS_VK_DECLARE_POINTER)
};
struct InstanceFunctions {
  HS_VK_INSTANCE_FUNCTIONS(HS_VK_DECLARE_POINTER)
};
struct DeviceFunctions {
  HS_VK_DEVICE_FUNCTIONS(HS_VK_DECLARE_POINTER)
};

// The opened loader library (dlopen handle). Move-only; closes the library on destruction, so it
// must outlive every instance created through it (Instance owns its Loader).
class Loader {
 public:
  // Opens $HS_VULKAN_LOADER if set (tests point it at a missing file to exercise this path), else
  // libvulkan.so.1. Throws hs::Error(Unsupported) naming the library and dlerror() when it is
  // missing or lacks vkGetInstanceProcAddr.
  static Loader open();

  Loader(Loader&& other) noexcept;
  Loader& operator=(Loader&& other) noexcept;
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;
  ~Loader();

  const GlobalFunctions& functions() const { return fn_; }
  const std::string& path() const { return path_; }

 private:
  Loader() = default;
  void* library_ = nullptr;
  std::string path_;
  GlobalFunctions fn_;
};

InstanceFunctions load_instance_functions(const GlobalFunctions& global, VkInstance instance);
DeviceFunctions load_device_functions(const InstanceFunctions& instance_fn, VkDevice device);

}  // namespace hs::vk
