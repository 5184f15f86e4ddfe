#include "vulkan/vulkan_loader.h"

#include <dlfcn.h>

#include <cstdlib>
#include <utility>

#include "core/error.h"

namespace hs::vk {

Loader Loader::open() {
  const char* override_path = std::getenv("HS_VULKAN_LOADER");
  Loader loader;
  loader.path_ = override_path && *override_path ? override_path : "libvulkan.so.1";
  dlerror();  // clear
  // RTLD_LOCAL: the loader's symbols stay out of the global namespace, so a host (Blender) that
  // loads its own Vulkan is unaffected.
  loader.library_ = dlopen(loader.path_.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!loader.library_) {
    const char* why = dlerror();
    fail(Status::Unsupported,
         "Vulkan loader " + loader.path_ + " could not be opened (" +
             std::string(why ? why : "unknown reason") +
             "); install a Vulkan driver (Debian: libvulkan1 and mesa-vulkan-drivers) or use "
             "the cpu backend");
  }
  loader.fn_.vkGetInstanceProcAddr =
      reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(loader.library_, "vkGetInstanceProcAddr"));
  if (!loader.fn_.vkGetInstanceProcAddr)
    fail(Status::Unsupported, "Vulkan loader " + loader.path_ + " has no vkGetInstanceProcAddr");
#define HS_VK_LOAD_GLOBAL(name) \
  loader.fn_.name = reinterpret_cast<PFN_##name>(loader.fn_.vkGetInstanceProcAddr(VK_NULL_HANDLE, #name));
  HS_VK_GLOBAL_FUNCTIONS(HS_VK_LOAD_GLOBAL)
#undef HS_VK_LOAD_GLOBAL
  if (!loader.fn_.vkCreateInstance)
    fail(Status::Unsupported, "Vulkan loader " + loader.path_ + " has no vkCreateInstance");
  return loader;
}

Loader::Loader(Loader&& other) noexcept
    : library_(std::exchange(other.library_, nullptr)), path_(std::move(other.path_)), fn_(other.fn_) {}

Loader& Loader::operator=(Loader&& other) noexcept {
  if (this != &other) {
    if (library_) dlclose(library_);
    library_ = std::exchange(other.library_, nullptr);
    path_ = std::move(other.path_);
    fn_ = other.fn_;
  }
  return *this;
}

Loader::~Loader() {
  if (library_) dlclose(library_);
}

InstanceFunctions load_instance_functions(const GlobalFunctions& global, VkInstance instance) {
  InstanceFunctions fn;
#define HS_VK_LOAD_INSTANCE(name)                                                        \
  fn.name = reinterpret_cast<PFN_##name>(global.vkGetInstanceProcAddr(instance, #name)); \
  if (!fn.name) fail(Status::Unsupported, "the Vulkan instance has no entry point " #name);
  HS_VK_INSTANCE_FUNCTIONS(HS_VK_LOAD_INSTANCE)
#undef HS_VK_LOAD_INSTANCE
  return fn;
}

DeviceFunctions load_device_functions(const InstanceFunctions& instance_fn, VkDevice device) {
  DeviceFunctions fn;
#define HS_VK_LOAD_DEVICE(name)                                                           \
  fn.name = reinterpret_cast<PFN_##name>(instance_fn.vkGetDeviceProcAddr(device, #name)); \
  if (!fn.name) fail(Status::Unsupported, "the Vulkan device has no entry point " #name);
  HS_VK_DEVICE_FUNCTIONS(HS_VK_LOAD_DEVICE)
#undef HS_VK_LOAD_DEVICE
  return fn;
}

}  // namespace hs::vk
