// Per-texel math of every shadow method: pure functions of one texel's accumulators, shared by
// the CPU passes and (mirrored line for line) by the compute shaders. Plain floats and arrays
// only, no containers, so the GLSL port is mechanical. Notation follows ALGORITHM.md.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace hs::texel {

constexpr int kMaxK = 8;                      // clusters, bins or layers per texel
constexpr float kSqrt3 = 1.7320508075688772f; // g: half-width of a uniform bin is sqrt(3) sigma
constexpr float kMaxFragmentOpacity = 0.9999f; // a in [0, 1): b = -ln(1 - a) stays finite (b <= 9.21)

// Optical weight of a fragment with opacity a (eq. 1): b = -ln(1 - a). It runs once per fragment
// per pass, so libm's log1pf (a fifth of a pass's time) is replaced by: the Taylor series for small a,
// where 1 - a would lose digits, and otherwise ln(x) = e ln 2 + 2 atanh((m - 1)/(m + 1)) with
// x = m 2^e, m in [sqrt(1/2), sqrt(2)). Relative error below 5e-7 over [0, kMaxFragmentOpacity]
// (checked against std::log1p in the tests).
inline float optical_weight(float a) {
  a = a < kMaxFragmentOpacity ? a : kMaxFragmentOpacity;
  if (a < 0.1f)
    return a * (1.0f + a * (1.0f / 2.0f + a * (1.0f / 3.0f + a * (1.0f / 4.0f + a * (1.0f / 5.0f + a * (1.0f / 6.0f +
               a * (1.0f / 7.0f + a * (1.0f / 8.0f + a * (1.0f / 9.0f)))))))));
  // 1 - a = m 2^e with m in [0.5, 1), read from the float's bits (1 - a >= 1e-4 is a normal float).
  const float x = 1.0f - a;
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int e = int((bits >> 23) & 0xffu) - 126;
  bits = (bits & 0x807fffffu) | (126u << 23);
  float m;
  std::memcpy(&m, &bits, sizeof m);
  if (m < 0.70710678f) m *= 2.0f, --e;
  const float u = (m - 1.0f) / (m + 1.0f), u2 = u * u;
  const float ln_m = 2.0f * u * (1.0f + u2 * (1.0f / 3.0f + u2 * (0.2f + u2 * (1.0f / 7.0f + u2 * (1.0f / 9.0f)))));
  return -(float(e) * 0.69314718056f + ln_m);
}

// Initial k-means centre k of K, uniform in [z_min, z_max] (the centres of K equal cells), scaled
// toward z_min by `init_scale` (1 = the paper's uniform choice; 0.25 = its "75% toward the
// light" variant).
inline float initial_centre(int k, int K, float z_min, float z_max, float init_scale) {
  return z_min + init_scale * (float(k) + 0.5f) / float(K) * (z_max - z_min);
}

// Index of the centre nearest to d among c[0..n). Ties go to the lower index, so the result
// is the same on every backend.
inline int nearest_centre(const float* c, int n, float d) {
  int best = 0;
  float best_dist = std::fabs(d - c[0]);
  for (int k = 1; k < n; ++k) {
    const float dist = std::fabs(d - c[k]);
    if (dist < best_dist) best = k, best_dist = dist;
  }
  return best;
}

// Compacts the non-empty clusters (W_k > 0) of pass 2 into means mu[0..n), returns n. Empty
// clusters are dropped (ALGORITHM.md pass 2). Means come out sorted because nearest-centre
// cells of sorted centres are ordered intervals.
inline int cluster_means(const float* W, const float* M, int K, float* mu) {
  int n = 0;
  for (int k = 0; k < K; ++k)
    if (W[k] > 0.0f) mu[n++] = M[k] / W[k];
  return n;
}

// Bins from cluster means and spreads (pass 4): [mu - g sigma, mu + g sigma], overlapping
// neighbours meet at their midpoint. Two guards the paper leaves implicit: the midpoint is kept
// between the two means so no bin inverts, and bins are clipped to [z_min, z_max] because no
// fragment lies outside it (an unclipped bin would shadow the space in front of the hair).
inline void cluster_bins(const float* mu, const float* sigma, int n, float z_min, float z_max, float* L, float* R) {
  for (int k = 0; k < n; ++k) {
    L[k] = mu[k] - kSqrt3 * sigma[k];
    R[k] = mu[k] + kSqrt3 * sigma[k];
  }
  for (int k = 0; k + 1 < n; ++k) {
    if (R[k] > L[k + 1]) {
      float m = 0.5f * (R[k] + L[k + 1]);
      m = m < mu[k] ? mu[k] : (m > mu[k + 1] ? mu[k + 1] : m);
      R[k] = m;
      L[k + 1] = m;
    }
  }
  for (int k = 0; k < n; ++k) {
    L[k] = L[k] < z_min ? z_min : (L[k] > z_max ? z_max : L[k]);
    R[k] = R[k] < L[k] ? L[k] : (R[k] > z_max ? z_max : R[k]);
  }
}

// Histogram bin of a fragment at depth d (pass 5): the first bin that contains d, else the bin
// of the nearest cluster mean.
inline int histogram_bin(const float* L, const float* R, const float* mu, int n, float d) {
  for (int k = 0; k < n; ++k)
    if (d >= L[k] && d <= R[k]) return k;
  return nearest_centre(mu, n, d);
}

// T(s) of a piecewise-linear bin representation (ALGORITHM.md step 6): each bin's total B_k ramps
// linearly across [L_k, R_k]; a zero-width bin is a step taken once s passes L_k.
inline float optical_depth_bins(const float* L, const float* R, const float* B, int n, float s) {
  float T = 0.0f;
  for (int k = 0; k < n; ++k) {
    const float w = R[k] - L[k];
    float f;
    if (w > 0.0f) {
      f = (s - L[k]) / w;
      f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
    } else {
      f = s > L[k] ? 1.0f : 0.0f;
    }
    T += B[k] * f;
  }
  return T;
}

// Uniform bins between lo and hi: bin j of N spans [lo + j (hi-lo)/N, lo + (j+1) (hi-lo)/N].
inline int uniform_bin(float lo, float hi, int N, float d) {
  if (!(hi > lo)) return 0;
  int j = int((d - lo) / (hi - lo) * float(N));
  return j < 0 ? 0 : (j >= N ? N - 1 : j);
}

inline float optical_depth_uniform(float lo, float hi, const float* B, int N, float s) {
  if (!(hi > lo)) {  // every fragment at one depth: a single step
    float total = 0.0f;
    for (int j = 0; j < N; ++j) total += B[j];
    return s > lo ? total : 0.0f;
  }
  const float x = (s - lo) / (hi - lo) * float(N);  // in bin units
  float T = 0.0f;
  for (int j = 0; j < N; ++j) {
    float f = x - float(j);
    f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
    T += B[j] * f;
  }
  return T;
}

// Deep opacity map layer boundaries, measured from the texel's front depth z0:
// D_k = ((k + 1) / (K + 1))^e * span for k = 0..K-1: Unreal's layer distribution (0.2, 0.4, 0.6,
// 0.8 raised to e = 3.1 for K = 4) generalised to K layers. Layer k holds fragments with D_{k-1} < d - z0 <= D_k (D_{-1} = 0);
// the last layer also takes everything beyond it, so the total is kept.
inline float dom_layer_end(int k, int K, float exponent, float span) {
  return std::pow((float(k) + 1.0f) / (float(K) + 1.0f), exponent) * span;
}

inline int dom_layer(float z0, float d, int K, float exponent, float span) {
  const float rel = d - z0;
  for (int k = 0; k + 1 < K; ++k)
    if (rel <= dom_layer_end(k, K, exponent, span)) return k;
  return K - 1;
}

inline float optical_depth_dom(float z0, const float* B, int K, float exponent, float span, float s) {
  float T = 0.0f;
  float start = z0;
  for (int k = 0; k < K; ++k) {
    const float end = z0 + dom_layer_end(k, K, exponent, span);
    const float w = end - start;
    float f = w > 0.0f ? (s - start) / w : (s > start ? 1.0f : 0.0f);
    f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
    T += B[k] * f;
    start = end;
  }
  return T;
}

// Error function, Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7). GLSL has no erf; both backends
// use this one so the prefilter matches bit for bit in spirit, not by luck.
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

// The Gaussian CDF Phi(x) (x in units of sigma) as a table with linear interpolation: the paper's
// "1D texture with a pre-filtered Gaussian profile". Both backends read the same table (the GPU
// gets it as a buffer); interpolation error is below 3e-6, and |x| > 4 clamps to 0 or 1
// (Phi(-4) = 3.2e-5).
constexpr int kCdfTableSize = 1025;
constexpr float kCdfRange = 4.0f;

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

inline float gaussian_cdf(const float* table, float x) {
  float u = (x + kCdfRange) * (float(kCdfTableSize - 1) / (2.0f * kCdfRange));
  if (u <= 0.0f) return 0.0f;
  if (u >= float(kCdfTableSize - 1)) return 1.0f;
  const int i = int(u);
  const float f = u - float(i);
  return table[i] + f * (table[i + 1] - table[i]);
}

}  // namespace hs::texel
