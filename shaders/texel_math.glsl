// GLSL mirror of native/src/shadow/texel_math.h, function for function (same names, same
// arithmetic in the same order), so that both backends compute the same per-texel values.
// Arrays are passed by value as float[HS_MAX_K]; `n` or `K` says how many entries are used.
// Loops over clusters run over all HS_MAX_K entries with a guard and [[unroll]], where the C++
// loops to n: the same result, and no loop back-edge (llvmpipe in Mesa 22 ends every loop of an
// invocation after 65535 back-edges in total; see vulkan_backend.cpp). Edit the two files together.
#ifndef HS_TEXEL_MATH_GLSL
#define HS_TEXEL_MATH_GLSL

#include "raster_shared.h"

const float kSqrt3 = 1.7320508075688772;
const float kMaxFragmentOpacity = 0.9999;

// b = -ln(1 - a): Taylor series for small a, else ln(x) = e ln 2 + 2 atanh((m - 1)/(m + 1)).
float optical_weight(float a) {
  a = a < kMaxFragmentOpacity ? a : kMaxFragmentOpacity;
  if (a < 0.1)
    return a * (1.0 + a * (1.0 / 2.0 + a * (1.0 / 3.0 + a * (1.0 / 4.0 + a * (1.0 / 5.0 + a * (1.0 / 6.0 +
               a * (1.0 / 7.0 + a * (1.0 / 8.0 + a * (1.0 / 9.0)))))))));
  int e;
  precise float m = frexp(1.0 - a, e);  // 1 - a = m 2^e, m in [0.5, 1)
  if (m < 0.70710678) m *= 2.0, --e;
  precise float u = (m - 1.0) / (m + 1.0);
  precise float u2 = u * u;
  precise float ln_m = 2.0 * u * (1.0 + u2 * (1.0 / 3.0 + u2 * (0.2 + u2 * (1.0 / 7.0 + u2 * (1.0 / 9.0)))));
  return -(float(e) * 0.69314718056 + ln_m);
}

float initial_centre(int k, int K, float z_min, float z_max, float init_scale) {
  precise float c = z_min + init_scale * (float(k) + 0.5) / float(K) * (z_max - z_min);
  return c;
}

// Ties go to the lower index.
int nearest_centre(float c[HS_MAX_K], int n, float d) {
  int best = 0;
  float best_dist = abs(d - c[0]);
  [[unroll]] for (int k = 1; k < HS_MAX_K; ++k) {
    const float dist = abs(d - c[k]);
    if (k < n && dist < best_dist) best = k, best_dist = dist;
  }
  return best;
}

int cluster_means(float W[HS_MAX_K], float M[HS_MAX_K], int K, out float mu[HS_MAX_K]) {
  int n = 0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) mu[k] = 0.0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (k < K && W[k] > 0.0) mu[n++] = M[k] / W[k];
  return n;
}

void cluster_bins(float mu[HS_MAX_K], float sigma[HS_MAX_K], int n, float z_min, float z_max,
                  out float L[HS_MAX_K], out float R[HS_MAX_K]) {
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) L[k] = 0.0, R[k] = 0.0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    precise float l = mu[k] - kSqrt3 * sigma[k];
    precise float r = mu[k] + kSqrt3 * sigma[k];
    if (k < n) L[k] = l, R[k] = r;
  }
  [[unroll]] for (int k = 0; k < HS_MAX_K - 1; ++k) {
    if (k + 1 < n && R[k] > L[k + 1]) {
      precise float m = 0.5 * (R[k] + L[k + 1]);
      m = m < mu[k] ? mu[k] : (m > mu[k + 1] ? mu[k + 1] : m);
      R[k] = m;
      L[k + 1] = m;
    }
  }
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    if (k < n) {
      L[k] = L[k] < z_min ? z_min : (L[k] > z_max ? z_max : L[k]);
      R[k] = R[k] < L[k] ? L[k] : (R[k] > z_max ? z_max : R[k]);
    }
  }
}

// The first bin that contains d, else the nearest mean's.
int histogram_bin(float L[HS_MAX_K], float R[HS_MAX_K], float mu[HS_MAX_K], int n, float d) {
  int found = -1;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k)
    if (found < 0 && k < n && d >= L[k] && d <= R[k]) found = k;
  return found >= 0 ? found : nearest_centre(mu, n, d);
}

// T(s) from K bins [L_k, R_k] holding B_k each, spread uniformly over the bin.
float optical_depth_bins(float L[HS_MAX_K], float R[HS_MAX_K], float B[HS_MAX_K], int n, float s) {
  precise float T = 0.0;
  [[unroll]] for (int k = 0; k < HS_MAX_K; ++k) {
    precise float w = R[k] - L[k];
    precise float f;
    if (w > 0.0) {
      f = (s - L[k]) / w;
      f = f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
    } else {
      f = s > L[k] ? 1.0 : 0.0;
    }
    if (k < n) T += B[k] * f;
  }
  return T;
}

int uniform_bin(float lo, float hi, int N, float d) {
  if (!(hi > lo)) return 0;
  precise float x = (d - lo) / (hi - lo) * float(N);
  int j = int(x);
  return j < 0 ? 0 : (j >= N ? N - 1 : j);
}

// Layer ends D_k come from PassParams::dom_layer_end (texel::dom_layer_end on the host, span 1).
int dom_layer(float z0, float d, int K, float layer_end[HS_MAX_K]) {
  precise float rel = d - z0;
  int layer = K - 1;
  [[unroll]] for (int k = HS_MAX_K - 2; k >= 0; --k)  // the first k with rel <= D_k, searched from the back
    if (k + 1 < K && rel <= layer_end[k]) layer = k;
  return layer;
}

// The Gaussian CDF from the shared table (texel::gaussian_cdf_table(), uploaded by the host),
// linearly interpolated.
const int kCdfTableSize = 1025;
const float kCdfRange = 4.0;

layout(std430, set = 0, binding = HS_BINDING_CDF) readonly buffer CdfBuffer { float cdf_table[]; };

float gaussian_cdf(float x) {
  precise float u = (x + kCdfRange) * (float(kCdfTableSize - 1) / (2.0 * kCdfRange));
  if (u <= 0.0) return 0.0;
  if (u >= float(kCdfTableSize - 1)) return 1.0;
  const int i = int(u);
  precise float f = u - float(i);
  const float t0 = cdf_table[i], t1 = cdf_table[i + 1];
  precise float v = t0 + f * (t1 - t0);
  return v;
}

#endif  // HS_TEXEL_MATH_GLSL
