// The SPIR-V of shaders/*.comp, compiled by glslc at build time and linked into the library
// (cmake/HsGlslShaders.cmake generates the table): nothing is read from disk at run time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace hs::vk {

struct EmbeddedShader {
  const char* name;       // the hs_glsl_shader() name, e.g. "cluster_means_fused"
  const uint32_t* words;  // SPIR-V
  size_t word_count;
};

extern const EmbeddedShader kEmbeddedShaders[];
extern const size_t kEmbeddedShaderCount;

// The shader called `name`; throws hs::Error(Internal) if the build did not embed it.
const EmbeddedShader& embedded_shader(const std::string& name);

}  // namespace hs::vk
