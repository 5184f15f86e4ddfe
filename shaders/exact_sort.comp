// exact per-texel step "sort": the texel's fragments sorted by (depth, b), as std::sort orders
// std::pair, with an in-place heapsort (no scratch memory, O(n log n) for deep texels), then the
// prefix sum T. With HS_FLOAT64 the sum runs in double like the CPU reference (Vulkan rounds
// double adds correctly, so T matches it bit for bit); without shaderFloat64 it is a
// Neumaier-compensated float sum, within one float ulp of the double sum.
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "pass_common.glsl"

layout(std430, set = 0, binding = HS_BINDING_EXACT_OFFSETS) readonly buffer ExactOffsetsBuffer {
  uint exact_offsets[];
};
layout(std430, set = 0, binding = HS_BINDING_EXACT_DEPTH) buffer ExactDepthBuffer { float exact_depth[]; };
layout(std430, set = 0, binding = HS_BINDING_EXACT_T) buffer ExactTBuffer { float exact_t[]; };

bool pair_less(uint i, uint j) {
  return exact_depth[i] < exact_depth[j] || (exact_depth[i] == exact_depth[j] && exact_t[i] < exact_t[j]);
}

void swap_pairs(uint i, uint j) {
  const float d = exact_depth[i], b = exact_t[i];
  exact_depth[i] = exact_depth[j], exact_t[i] = exact_t[j];
  exact_depth[j] = d, exact_t[j] = b;
}

// Unrolled over the heap's levels (a heap of < 2^32 entries is at most 32 deep), so a deep texel's
// sort costs loop back-edges only in the two heap loops: llvmpipe (Mesa 22) ends an invocation's
// loops after 65535 back-edges in all.
void sift_down(uint base, uint root, uint n) {
  bool done = false;
  [[unroll]] for (int level = 0; level < 32; ++level) {
    done = done || !(2u * root + 1u < n);
    if (!done) {
      uint child = 2u * root + 1u;
      if (child + 1u < n && pair_less(base + child, base + child + 1u)) ++child;
      done = !pair_less(base + root, base + child);
      if (!done) {
        swap_pairs(base + root, base + child);
        root = child;
      }
    }
  }
}

void main() {
  if (!owns_texel()) return;
  const uint texel = owned_texel_index();
  const uint begin = exact_offsets[texel], end = exact_offsets[texel + 1u];
  const uint n = end - begin;
  if (n < 1u) return;
  for (uint start = n / 2u; start > 0u; --start) sift_down(begin, start - 1u, n);
  for (uint last = n - 1u; last > 0u; --last) {
    swap_pairs(begin, begin + last);
    sift_down(begin, 0u, last);
  }
#ifdef HS_FLOAT64
  double T = 0.0lf;
  for (uint j = begin; j < end; ++j) {
    T += double(exact_t[j]);
    exact_t[j] = float(T);
  }
#else
  precise float T = 0.0, c = 0.0;
  for (uint j = begin; j < end; ++j) {
    const float b = exact_t[j];
    precise float s = T + b;
    c += abs(T) >= abs(b) ? (T - s) + b : (b - s) + T;
    T = s;
    exact_t[j] = T + c;
  }
#endif
}
