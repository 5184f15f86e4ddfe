// Per-texel math of every shadow method. The kernels both backends run are written once, in
// shaders/texel_math_shared.h (C++ and GLSL); this header adds what only the host computes: the
// deep opacity map's layer ends, the error function behind the Gaussian CDF table and the table
// itself.
#pragma once

#include <cmath>
#include <cstdint>

#include "texel_math_shared.h"
#include "visibility_lookup_shared.h"
#include "dc_plus_shared.h"  // after the lookup accessors it reads through

namespace hs::texel {

// The CPU's lookups read uniform bins through the shared decode (visibility_lookup_shared.h).
using lookup::optical_depth_uniform;

// Deep opacity map layer ends, measured from the texel's front depth z0:
// D_k = ((k + 1) / (K + 1))^e * span for k = 0..K-1: Unreal's layer distribution (0.2, 0.4, 0.6,
// 0.8 raised to e = 3.1 for K = 4) generalised to K layers (dom_layer in texel_math_shared.h).
inline float dom_layer_end(int k, int K, float exponent, float span) {
  return std::pow((float(k) + 1.0f) / (float(K) + 1.0f), exponent) * span;
}
struct DomLayerEnds {
  float end[kMaxK] = {};
  DomLayerEnds(int K, float exponent, float span) {
    for (int k = 0; k < K && k < kMaxK; ++k) end[k] = dom_layer_end(k, K, exponent, span);
  }
};

// Error function, Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7), behind the Gaussian CDF table
// both backends read (GLSL has no erf).
inline float erf_approx(float x) {
  const float sign = x < 0.0f ? -1.0f : 1.0f;
  x = std::fabs(x);
  const float t = 1.0f / (1.0f + 0.3275911f * x);
  const float y =
      1.0f - (((((1.061405429f * t - 1.453152027f) * t) + 1.421413741f) * t - 0.284496736f) * t + 0.254829592f) * t *
                 std::exp(-x * x);
  return sign * y;
}

// Fraction of a unit Gaussian (sigma) that lies in [a, b]: the prefiltered box [a, b].
inline float gaussian_box(float a, float b, float sigma) {
  const float k = 0.70710678118654752f / sigma;
  return 0.5f * (erf_approx(b * k) - erf_approx(a * k));
}

// The table gaussian_cdf (texel_math_shared.h) reads on both backends.
struct GaussianCdfTable {
  float value[kCdfTableSize];
  GaussianCdfTable() {
    for (int i = 0; i < kCdfTableSize; ++i) {
      const float x = -kCdfRange + 2.0f * kCdfRange * float(i) / float(kCdfTableSize - 1);
      value[i] = 0.5f * (1.0f + erf_approx(x * 0.70710678118654752f));
    }
  }
};

inline const GaussianCdfTable& gaussian_cdf_table() {
  static const GaussianCdfTable table;
  return table;
}

}  // namespace hs::texel
