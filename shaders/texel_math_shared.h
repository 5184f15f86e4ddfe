// Per-texel math of every shadow method, written once for both backends: pure functions of one
// texel's accumulators that the CPU passes (shadow/texel_math.h includes this file) and the compute
// shaders (through tile_raster.glsl and the per-texel passes) run as the same text. Notation
// follows ALGORITHM.md. The dialect is shaders/shared_lang.h.
#ifndef HS_TEXEL_MATH_SHARED_H
#define HS_TEXEL_MATH_SHARED_H

#include "shared_lang.h"

#ifdef __cplusplus
namespace hs::texel {
using namespace hs::glsl;
HS_CONST int kMaxK = HS_MAX_K;  // clusters, bins or layers per texel
#endif

HS_CONST float kSqrt3 = 1.7320508075688772f;    // g: half-width of a uniform bin is sqrt(3) sigma
HS_CONST float kMaxFragmentOpacity = 0.9999f;   // a in [0, 1): b = -ln(1 - a) stays finite (b <= 9.21)

// Optical weight of a fragment with opacity a (eq. 1): b = -ln(1 - a). It runs once per fragment
// per pass, so libm's log1pf (a fifth of a pass's time on the CPU) is replaced by: the Taylor
// series for small a, where 1 - a would lose digits, and otherwise
// ln(x) = e ln 2 + 2 atanh((m - 1)/(m + 1)) with x = m 2^e, m in [sqrt(1/2), sqrt(2)). Relative
// error below 5e-7 over [0, kMaxFragmentOpacity] (checked against std::log1p in the tests).
HS_INLINE float optical_weight(float a) {
  a = a < kMaxFragmentOpacity ? a : kMaxFragmentOpacity;
  if (a < 0.1f)
    return a * (1.0f + a * (1.0f / 2.0f + a * (1.0f / 3.0f + a * (1.0f / 4.0f + a * (1.0f / 5.0f + a * (1.0f / 6.0f +
               a * (1.0f / 7.0f + a * (1.0f / 8.0f + a * (1.0f / 9.0f)))))))));
  // 1 - a = m 2^e with m in [0.5, 1), read from the float's bits (1 - a >= 1e-4 is a normal float).
  const float x = 1.0f - a;
  uint bits = floatBitsToUint(x);
  int e = int((bits >> 23) & 0xffu) - 126;
  bits = (bits & 0x807fffffu) | (126u << 23);
  HS_PRECISE float m = uintBitsToFloat(bits);
  if (m < 0.70710678f) {
    m *= 2.0f;
    --e;
  }
  HS_PRECISE float u = (m - 1.0f) / (m + 1.0f);
  HS_PRECISE float u2 = u * u;
  HS_PRECISE float ln_m =
      2.0f * u * (1.0f + u2 * (1.0f / 3.0f + u2 * (0.2f + u2 * (1.0f / 7.0f + u2 * (1.0f / 9.0f)))));
  return -(float(e) * 0.69314718056f + ln_m);
}

// Initial k-means centre k of K, uniform in [z_min, z_max] (the centres of K equal cells), scaled
// toward z_min by `init_scale` (1 = the paper's uniform choice; 0.25 = its "75% toward the
// light" variant).
HS_INLINE float initial_centre(int k, int K, float z_min, float z_max, float init_scale) {
  HS_PRECISE float c = z_min + init_scale * (float(k) + 0.5f) / float(K) * (z_max - z_min);
  return c;
}

// Index of the centre nearest to d among c[0..n). Ties go to the lower index, so the result
// is the same on every backend.
HS_INLINE int nearest_centre(const float c[HS_MAX_K], int n, float d) {
  int best = 0;
  float best_dist = abs(d - c[0]);
  HS_FOR_K(k, 1, n) {
    const float dist = abs(d - c[k]);
    if (dist < best_dist) {
      best = k;
      best_dist = dist;
    }
  }
  return best;
}

// The per-fragment cluster sums are macros, not functions: GLSL passes arrays by value, and copying
// a texel's two or three sum arrays in and out for every fragment doubled the pass on llvmpipe.
// Arguments are evaluated more than once: pass names, not expressions with side effects.

// Pass 2 of dc for a fragment at depth d with optical weight b: one k-means step from the initial
// centres c[0..K), W_k += b and M_k += b d for the nearest centre's cluster.
#define HS_ADD_TO_CLUSTER_MEANS(c, K, d, b, W, M) \
  {                                               \
    const int k_ = nearest_centre(c, K, d);       \
    W[k_] += b;                                   \
    HS_PRECISE float m_ = M[k_] + (b) * (d);      \
    M[k_] = m_;                                   \
  }

// Pass 2 of dc-fused: W_k, and the moments about the initial centre, M'_k += b r and Q_k += b r^2
// with r = d - c_k. Moments about c_k keep the variance free of the cancellation that
// sum b d^2 - W mu^2 suffers in float.
#define HS_ADD_TO_CLUSTER_MOMENTS(c, K, d, b, W, M, Q) \
  {                                                    \
    const int k_ = nearest_centre(c, K, d);            \
    W[k_] += b;                                        \
    HS_PRECISE float r_ = (d) - c[k_];                 \
    HS_PRECISE float m_ = M[k_] + (b) * r_;            \
    HS_PRECISE float q_ = Q[k_] + (b) * r_ * r_;       \
    M[k_] = m_;                                        \
    Q[k_] = q_;                                        \
  }

// Pass 3 of dc: the spread about the nearest of the n means. The cluster is re-formed around the
// means, so its weight is re-summed too (W'_k += b, S_k += b r^2): sigma^2 = S_k / W'_k is then
// eq. 3 over one consistent set.
#define HS_ADD_TO_CLUSTER_SPREAD(mu, n, d, b, W, S) \
  {                                                 \
    const int k_ = nearest_centre(mu, n, d);        \
    HS_PRECISE float r_ = (d) - mu[k_];             \
    W[k_] += b;                                     \
    HS_PRECISE float s_ = S[k_] + (b) * r_ * r_;    \
    S[k_] = s_;                                     \
  }

// dc's spreads for the bins step: sigma_k = sqrt(S_k / W'_k), 0 for a cluster the spread pass left
// empty.
HS_INLINE void cluster_spreads(const float W[HS_MAX_K], const float S[HS_MAX_K], int n, HS_INOUT_ARRAY float sigma[HS_MAX_K]) {
  HS_FOR_K(k, 0, n) {
    sigma[k] = W[k] > 0.0f ? sqrt(S[k] / W[k]) : 0.0f;
  }
}

// dc-fused's bins step: the non-empty clusters' means and spreads from pass 2's moments about the
// initial centres, compacted into mu[0..n) and sigma[0..n); returns n.
HS_INLINE int clusters_from_moments(const float W[HS_MAX_K], const float M[HS_MAX_K], const float Q[HS_MAX_K], int K,
                                    float z_min, float z_max, float init_scale, HS_INOUT_ARRAY float mu[HS_MAX_K],
                                    HS_INOUT_ARRAY float sigma[HS_MAX_K]) {
  int n = 0;
  HS_FOR_K(k, 0, K) {
    if (W[k] > 0.0f) {
      const float c = initial_centre(k, K, z_min, z_max, init_scale);
      HS_PRECISE float mean_offset = M[k] / W[k];
      HS_PRECISE float m = c + mean_offset;
      HS_PRECISE float variance = Q[k] / W[k] - mean_offset * mean_offset;
      mu[n] = m;
      sigma[n] = sqrt(max(0.0f, variance));
      ++n;
    }
  }
  return n;
}

// Compacts the non-empty clusters (W_k > 0) of pass 2 into means mu[0..n), returns n. Empty
// clusters are dropped (ALGORITHM.md pass 2). Means come out sorted because nearest-centre
// cells of sorted centres are ordered intervals.
HS_INLINE int cluster_means(const float W[HS_MAX_K], const float M[HS_MAX_K], int K, HS_INOUT_ARRAY float mu[HS_MAX_K]) {
  int n = 0;
  HS_FOR_K(k, 0, K) {
    if (W[k] > 0.0f) mu[n++] = M[k] / W[k];
  }
  return n;
}

// Bins from cluster means and spreads (pass 4): [mu - g sigma, mu + g sigma], overlapping
// neighbours meet at their midpoint. Two guards the paper leaves implicit: the midpoint is kept
// between the two means so no bin inverts, and bins are clipped to [z_min, z_max] because no
// fragment lies outside it (an unclipped bin would shadow the space in front of the hair).
// Writes L and R for k < n only.
HS_INLINE void cluster_bins(const float mu[HS_MAX_K], const float sigma[HS_MAX_K], int n, float z_min, float z_max,
                            HS_INOUT_ARRAY float L[HS_MAX_K], HS_INOUT_ARRAY float R[HS_MAX_K]) {
  HS_FOR_K(k, 0, n) {
    HS_PRECISE float l = mu[k] - kSqrt3 * sigma[k];
    HS_PRECISE float r = mu[k] + kSqrt3 * sigma[k];
    L[k] = l;
    R[k] = r;
  }
  HS_FOR_K(k, 0, n - 1) {
    if (R[k] > L[k + 1]) {
      HS_PRECISE float m = 0.5f * (R[k] + L[k + 1]);
      m = m < mu[k] ? mu[k] : (m > mu[k + 1] ? mu[k + 1] : m);
      R[k] = m;
      L[k + 1] = m;
    }
  }
  HS_FOR_K(k, 0, n) {
    L[k] = L[k] < z_min ? z_min : (L[k] > z_max ? z_max : L[k]);
    R[k] = R[k] < L[k] ? L[k] : (R[k] > z_max ? z_max : R[k]);
  }
}

// Histogram bin of a fragment at depth d (pass 5): the first bin that contains d, else the bin
// of the nearest cluster mean.
HS_INLINE int histogram_bin(const float L[HS_MAX_K], const float R[HS_MAX_K], const float mu[HS_MAX_K], int n, float d) {
  HS_FOR_K(k, 0, n) {
    if (d >= L[k] && d <= R[k]) return k;
  }
  return nearest_centre(mu, n, d);
}

// T(s) of a piecewise-linear bin representation (ALGORITHM.md step 6): each bin's total B_k ramps
// linearly across [L_k, R_k]; a zero-width bin is a step taken once s passes L_k.
HS_INLINE float optical_depth_bins(const float L[HS_MAX_K], const float R[HS_MAX_K], const float B[HS_MAX_K], int n,
                                   float s) {
  HS_PRECISE float T = 0.0f;
  HS_FOR_K(k, 0, n) {
    HS_PRECISE float w = R[k] - L[k];
    HS_PRECISE float f;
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
HS_INLINE int uniform_bin(float lo, float hi, int N, float d) {
  if (!(hi > lo)) return 0;
  HS_PRECISE float x = (d - lo) / (hi - lo) * float(N);
  const int j = int(x);
  return j < 0 ? 0 : (j >= N ? N - 1 : j);
}

// Occupancy maps (occ): bit i of `bits` over the texel's range belongs to slab (i * M) / bits of
// M, and a fragment sets its bit when its b exceeds `threshold` x the texel's largest b. Both
// backends accumulate with these; the lookup is shadow/baseline_math.h (CPU).
HS_INLINE int occ_slab_of_bit(int bit, int bits, int M) { return (bit * M) / bits; }
HS_INLINE bool occ_sets_bit(float b, float threshold, float b_max) { return b > threshold * b_max; }

// Deep opacity map layers, measured from the texel's front depth z0 (Unreal's layout generalised
// to K layers): layer k holds fragments with D_{k-1} < d - z0 <= D_k (D_{-1} = 0), the last layer
// everything beyond too, so the total is kept. The ends D_k come from dom_layer_end (below in C++;
// the device gets them computed on the host, since std::pow and GLSL's pow may differ).
HS_INLINE int dom_layer(float z0, float d, int K, const float layer_end[HS_MAX_K]) {
  HS_PRECISE float rel = d - z0;
  HS_FOR_K(k, 0, K - 1) {
    if (rel <= layer_end[k]) return k;
  }
  return K - 1;
}

HS_INLINE float optical_depth_dom(float z0, const float B[HS_MAX_K], int K, const float layer_end[HS_MAX_K], float s) {
  HS_PRECISE float T = 0.0f;
  HS_PRECISE float start = z0;
  HS_FOR_K(k, 0, K) {
    HS_PRECISE float end = z0 + layer_end[k];
    HS_PRECISE float w = end - start;
    HS_PRECISE float f = w > 0.0f ? (s - start) / w : (s > start ? 1.0f : 0.0f);
    f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
    T += B[k] * f;
    start = end;
  }
  return T;
}

// The Gaussian CDF Phi(x) (x in units of sigma) as a table with linear interpolation: the paper's
// "1D texture with a pre-filtered Gaussian profile". Both backends read the same table (the device
// gets it as a buffer, HS_BINDING_CDF); interpolation error is below 3e-6, and |x| > 4 clamps to 0
// or 1 (Phi(-4) = 3.2e-5).
HS_CONST int kCdfTableSize = 1025;
HS_CONST float kCdfRange = 4.0f;

// The table is a parameter in C++ and the bound buffer `cdf_table` in GLSL: HS_CDF_PARAM declares
// it and HS_CDF_ARG passes it on.
#ifdef __cplusplus
#define HS_CDF_PARAM const float* cdf_table,
#define HS_CDF_ARG cdf_table,
#else
#define HS_CDF_PARAM
#define HS_CDF_ARG
#endif

HS_INLINE float gaussian_cdf(HS_CDF_PARAM float x) {
  HS_PRECISE float u = (x + kCdfRange) * (float(kCdfTableSize - 1) / (2.0f * kCdfRange));
  if (u <= 0.0f) return 0.0f;
  if (u >= float(kCdfTableSize - 1)) return 1.0f;
  const int i = int(u);
  HS_PRECISE float f = u - float(i);
  const float t0 = cdf_table[i], t1 = cdf_table[i + 1];
  HS_PRECISE float v = t0 + f * (t1 - t0);
  return v;
}

#ifdef __cplusplus
}  // namespace hs::texel
#endif

#endif  // HS_TEXEL_MATH_SHARED_H
