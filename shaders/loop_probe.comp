// Measures the driver's loop limit: llvmpipe in Mesa 22 (Debian 12's lavapipe) ends every loop
// of an invocation once 65535 back-edges have run in all, silently. One invocation counts to
// params.width; the host reads how far it got (vulkan_backend.cpp refuses builds that would
// exceed a limit instead of returning truncated results).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"

layout(std430, set = 0, binding = HS_BINDING_TEXELS) writeonly buffer ResultBuffer { uint result[]; };

void main() {
  if (gl_LocalInvocationIndex != 0u || gl_WorkGroupID.x != 0u || gl_WorkGroupID.y != 0u) return;
  uint n = 0u;
  for (int i = 0; i < params.width; ++i) n += 1u + uint(i & 1) - uint(i & 1);
  result[0] = n;
}
