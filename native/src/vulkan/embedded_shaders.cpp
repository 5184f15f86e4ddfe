#include "vulkan/embedded_shaders.h"

#include "core/error.h"

namespace hs::vk {

const EmbeddedShader& embedded_shader(const std::string& name) {
  for (size_t i = 0; i < kEmbeddedShaderCount; ++i)
    if (name == kEmbeddedShaders[i].name) return kEmbeddedShaders[i];
  fail(Status::Internal,
       "Vulkan: no embedded shader named '" + name + "' (cmake/HsVulkanBackend.cmake lists them)");
}

}  // namespace hs::vk
