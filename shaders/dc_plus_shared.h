// dc-plus, the DC family with named choices (Settings::dcplus_*), written once for both backends:
// the initial centres (uniform cells or weight quantiles), the Lloyd step's update, the occupancy
// bits, the 16-bit storage and the lookup T(s). The CPU's passes (cpu/dc_plus_program.cpp), the
// compute shaders (dcplus_*.comp), VisibilityMap::texel_optical_depth and the camera view's
// resolve (camera_shading.glsl) run this text. Layout: HS_DCPLUS_* in texel_layout_shared.h.
//
// Clusters follow ALGORITHM.md's k-means with moments about the current centre (W, sum b r,
// sum b r^2, r = d - c: HS_ADD_TO_CLUSTER_MOMENTS), so every assignment pass updates the means and
// gives the spreads. A cluster is reconstructed as a Gaussian CDF, T_k(s) = W_k Phi((s - mu_k) /
// sigma_k), or as the paper's ramp over its bin. With occupancy bits each cluster's distribution is
// restricted to the occupied cells of [z_min, z_max] and renormalised.
//
// GLSL includers include texel_math.glsl (the CDF table) first; the lookup part needs
// HS_DCPLUS_LOOKUP and the accessors of visibility_lookup_shared.h (light_texels, light_texel_words).
#ifndef HS_DC_PLUS_SHARED_H
#define HS_DC_PLUS_SHARED_H

#include "shared_lang.h"
#include "texel_layout_shared.h"
#include "texel_math_shared.h"

#ifdef __cplusplus
namespace hs::texel {
#endif

HS_CONST int kDcPlusMaxSlices = 64;    // Settings' kMaxInitSlices
HS_CONST int kDcPlusCells = 64;        // occupancy bits
HS_CONST float kDcPlusOccupancyRel = 0.25f;  // a fragment sets its cell's bit when b > this x max b
// A masked cluster keeps its unmasked distribution where the occupied cells hold less than this
// fraction of it: renormalising a remnant that small would move the whole cluster onto it.
HS_CONST float kDcPlusMinMaskedMass = 1e-3f;

// The uniform-cells centres (the paper's, init_scale 1): texel::initial_centre.
// Quantile centres: c_k at the b-weighted quantile (k + 1/2) / K of the texel's histogram of N
// slices over the global depth [0, 1], linear within a slice, each slice clipped to [z_min, z_max]
// (no fragment lies outside it). A texel without weight gets the uniform cells.
HS_INLINE void quantile_centres(const float hist[kDcPlusMaxSlices], int N, float z_min, float z_max, int K,
                                HS_INOUT_ARRAY float c[HS_MAX_K]) {
  // Only the slices of [z_min, z_max] hold weight (uniform_bin is monotonic in d): the others
  // would add zeros, which change no sum.
  const int j0 = uniform_bin(0.0f, 1.0f, N, z_min), j1 = uniform_bin(0.0f, 1.0f, N, z_max);
  HS_PRECISE float total = 0.0f;
  for (int j = j0; j <= j1; ++j) total += hist[j];
  if (!(total > 0.0f)) {
    HS_FOR_K(k, 0, K) { c[k] = initial_centre(k, K, z_min, z_max, 1.0f); }
    return;
  }
  int k = 0;
  HS_PRECISE float before = 0.0f;  // weight of the slices before j
  for (int j = j0; j <= j1 && k < K; ++j) {
    const float h = hist[j];
    HS_PRECISE float after = before + h;
    // Every quantile this slice reaches (the last slice takes any left by rounding); the slice's
    // bounds only where one does: two divisions a slice were most of this step's time.
    for (; k < K; ++k) {
      HS_PRECISE float target = (float(k) + 0.5f) / float(K) * total;
      if (!(target <= after) && j < j1) break;
      HS_PRECISE float lo = max(float(j) / float(N), z_min);
      HS_PRECISE float hi = min(float(j + 1) / float(N), z_max);
      hi = max(hi, lo);
      HS_PRECISE float f = h > 0.0f ? (target - before) / h : 0.5f;
      f = f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
      c[k] = lo + f * (hi - lo);
    }
    before = after;
  }
}

// The occupancy cell (0..63) of depth d in [z_min, z_max].
HS_INLINE int occupancy_cell(float z_min, float z_max, float d) { return uniform_bin(z_min, z_max, kDcPlusCells, d); }

// Front cells (HS_DCPLUS_FRONT_CELLS, dcplus_occupancy "bits64_front"): cell j covers the fraction
// e(j / 64) .. e((j + 1) / 64) of [z_min, z_max], e(x) = ((1 + p x)^2 - 1) / a, p = sqrt(1 + a) - 1:
// with a = 24 (p = 4) the cells grow linearly from 1/3 of the equal width at z_min to 5/3 at z_max
// (a = 8 and 48 measured too: Sintel 1024², L1 / L2 / L3 0.00953 / 0.01119 / 0.01022 and 0.00947 /
// 0.01088 / 0.01046, against 0.00946 / 0.01100 / 0.01030 at 24 and 0.00988 / 0.01182 / 0.01049 equal).
// Under a grazing light a texel's range runs far behind the depth where V is ~0, where cells
// resolve nothing that matters, while the front, where V is sensitive, was coarse. The inverse
// costs one sqrt per fragment that sets a bit.
HS_CONST float kDcPlusFrontA = 24.0f;
HS_CONST float kDcPlusFrontP = 4.0f;  // sqrt(1 + kDcPlusFrontA) - 1
HS_INLINE int occupancy_front_cell(float z_min, float z_max, float d) {
  if (!(z_max > z_min)) return 0;
  HS_PRECISE float u = (d - z_min) / (z_max - z_min);
  u = u < 0.0f ? 0.0f : (u > 1.0f ? 1.0f : u);
  HS_PRECISE float r = sqrt(1.0f + kDcPlusFrontA * u);
  HS_PRECISE float x = (r - 1.0f) * (float(kDcPlusCells) / kDcPlusFrontP);
  const int j = int(x);
  return j >= kDcPlusCells ? kDcPlusCells - 1 : j;
}
// The front edge of cell j (0..64; 64 is z_max) of `format`'s cells.
HS_INLINE float occupancy_edge(uint format, float z_min, float z_max, int j) {
  if (j >= kDcPlusCells) return z_max;
  HS_PRECISE float range = z_max - z_min;
  if ((format & HS_DCPLUS_FRONT_CELLS) == 0u) {
    HS_PRECISE float cell = range / float(kDcPlusCells);
    return z_min + float(j) * cell;
  }
  HS_PRECISE float y = 1.0f + kDcPlusFrontP * (float(j) / float(kDcPlusCells));
  HS_PRECISE float e = (y * y - 1.0f) / kDcPlusFrontA;
  return z_min + e * range;
}

// After a Lloyd pass: the non-empty clusters' means, spreads and weights from the moments about
// the centres c[0..n), compacted into mu, sigma, W_out (slots m..n zeroed); returns their count m. Means stay sorted
// (nearest-centre cells of sorted centres are ordered intervals).
HS_INLINE int lloyd_update(const float W[HS_MAX_K], const float M[HS_MAX_K], const float Q[HS_MAX_K],
                           const float c[HS_MAX_K], int n, HS_INOUT_ARRAY float mu[HS_MAX_K],
                           HS_INOUT_ARRAY float sigma[HS_MAX_K], HS_INOUT_ARRAY float W_out[HS_MAX_K]) {
  int m = 0;
  HS_FOR_K(k, 0, n) {
    if (W[k] > 0.0f) {
      HS_PRECISE float mean_offset = M[k] / W[k];
      HS_PRECISE float mean = c[k] + mean_offset;
      HS_PRECISE float variance = Q[k] / W[k] - mean_offset * mean_offset;
      mu[m] = mean;
      sigma[m] = sqrt(max(0.0f, variance));
      W_out[m] = W[k];
      ++m;
    }
  }
  HS_FOR_K(k, 0, n) {  // the dropped clusters' slots (the caller's arrays may hold only n)
    if (k >= m) mu[k] = 0.0f, sigma[k] = 0.0f, W_out[k] = 0.0f;
  }
  return m;
}

// 16-bit storage: unorm16 of x in [0, 1] (clamped), and back.
HS_INLINE uint unorm16(float x) {
  HS_PRECISE float v = (x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x)) * 65535.0f + 0.5f;
  return uint(v);
}
HS_INLINE float from_unorm16(uint q) { return float(q) / 65535.0f; }

#ifdef __cplusplus
// GLSL's packHalf2x16 / unpackHalf2x16 on the CPU: IEEE binary16 with round to nearest even (a
// device may round otherwise, which the parity tests allow for). By bits, not by the compiler's
// _Float16, which clang 14 (the fuzz and sanitizer builds) does not have on x86.
inline uint16_t half_bits(float x) {
  const uint32_t f = floatBitsToUint(x);
  const uint32_t sign = (f >> 16) & 0x8000u, abs = f & 0x7fffffffu;
  if (abs >= 0x7f800000u)  // inf, or NaN (kept quiet, with its top payload bits)
    return uint16_t(sign | 0x7c00u | (abs > 0x7f800000u ? 0x200u | ((abs >> 13) & 0x3ffu) : 0u));
  if (abs >= 0x477ff000u) return uint16_t(sign | 0x7c00u);  // from 65520 (the tie above 65504) up: inf
  if (abs < 0x38800000u) {     // below 2^-14: a subnormal half in units of 2^-24, or zero
    if (abs <= 0x33000000u) return uint16_t(sign);  // up to 2^-25 (a tie, to even): zero
    const uint32_t e = abs >> 23, m = (abs & 0x7fffffu) | 0x800000u;  // x = m 2^(e - 150)
    const uint32_t shift = 126u - e, half = 1u << (shift - 1u), rem = m & ((1u << shift) - 1u);
    uint32_t q = m >> shift;
    if (rem > half || (rem == half && (q & 1u) != 0u)) ++q;  // may carry into the smallest normal
    return uint16_t(sign | q);
  }
  uint32_t h = (abs - 0x38000000u) >> 13;  // exponent rebiased 127 -> 15, 10 mantissa bits
  const uint32_t rem = abs & 0x1fffu;
  if (rem > 0x1000u || (rem == 0x1000u && (h & 1u) != 0u)) ++h;  // a carry may raise the exponent
  return uint16_t(sign | h);
}
inline float half_value(uint16_t u) {
  const uint32_t sign = uint32_t(u & 0x8000u) << 16, e = (u >> 10) & 0x1fu, m = u & 0x3ffu;
  if (e == 0u) return uintBitsToFloat(floatBitsToUint(float(m) * 5.9604644775390625e-8f) | sign);  // m 2^-24
  if (e == 31u) return uintBitsToFloat(sign | 0x7f800000u | (m << 13));
  return uintBitsToFloat(sign | ((e + 112u) << 23) | (m << 13));
}
inline uint pack_half2(float a, float b) { return uint(half_bits(a)) | (uint(half_bits(b)) << 16); }
inline void unpack_half2(uint w, float& a, float& b) {
  a = half_value(uint16_t(w & 0xffffu));
  b = half_value(uint16_t(w >> 16));
}
#else
uint pack_half2(float a, float b) { return packHalf2x16(vec2(a, b)); }
void unpack_half2(uint w, out float a, out float b) {
  const vec2 v = unpackHalf2x16(w);
  a = v.x;
  b = v.y;
}
#endif

// A texel's clusters in registers, as stored (q16: after the round trip).
struct DcPlusTexel {
  float z_min, z_max;
  float mu[HS_MAX_K], sigma[HS_MAX_K], W[HS_MAX_K];
  uint bits_lo, bits_hi;  // cells 0..31, 32..63
};

// The texel's words (stride HS_DCPLUS_STRIDE(K, format)) from its clusters, into words[0..stride).
// A texel no fragment reached keeps z_min = HS_NO_FRAGMENT_DEPTH and no weight.
HS_INLINE void dcplus_pack(HS_IN(DcPlusTexel) t, int K, uint format, HS_INOUT_ARRAY uint words[3 * HS_MAX_K + 4]) {
  words[HS_DCPLUS_Z_MIN_AT] = floatBitsToUint(t.z_min);
  words[HS_DCPLUS_Z_MAX_AT] = floatBitsToUint(t.z_max);
  const int c = HS_DCPLUS_CLUSTERS_AT;
  if ((format & HS_DCPLUS_Q16) != 0u) {
    HS_PRECISE float range = t.z_max - t.z_min;
    const float inv = range > 0.0f ? 1.0f / range : 0.0f;
    HS_FOR_K(k, 0, K) {
      HS_PRECISE float m = (t.mu[k] - t.z_min) * inv;
      HS_PRECISE float s = t.sigma[k] * inv;
      words[c + k] = unorm16(m) | (unorm16(s) << 16);
    }
    HS_FOR_K(i, 0, (K + 1) / 2) {
      words[c + K + i] = pack_half2(t.W[2 * i], 2 * i + 1 < K ? t.W[2 * i + 1] : 0.0f);
    }
  } else {
    HS_FOR_K(k, 0, K) {
      words[c + k] = floatBitsToUint(t.mu[k]);
      words[c + K + k] = floatBitsToUint(t.sigma[k]);
      words[c + 2 * K + k] = floatBitsToUint(t.W[k]);
    }
  }
  if ((format & HS_DCPLUS_OCCUPANCY) != 0u) {
    words[HS_DCPLUS_BITS_AT(K, format)] = t.bits_lo;
    words[HS_DCPLUS_BITS_AT(K, format) + 1] = t.bits_hi;
  }
}

// The fraction of cluster k's distribution in front of depth x: Phi((x - mu) / sigma), a step
// at mu where sigma = 0; the ramp across [L, R] (a step at L where R = L).
HS_INLINE float dcplus_cdf(HS_CDF_PARAM bool ramp, float mu, float sigma, float L, float R, float x) {
  if (ramp) {
    HS_PRECISE float w = R - L;
    if (!(w > 0.0f)) return x > L ? 1.0f : 0.0f;
    HS_PRECISE float f = (x - L) / w;
    return f < 0.0f ? 0.0f : (f > 1.0f ? 1.0f : f);
  }
  if (!(sigma > 0.0f)) return x > mu ? 1.0f : 0.0f;
  HS_PRECISE float u = (x - mu) / sigma;
  return gaussian_cdf(HS_CDF_ARG u);
}

// The lowest set bit of w != 0 (GLSL's findLSB).
#ifdef __cplusplus
inline int lowest_bit(uint w) { return __builtin_ctz(w); }
#else
int lowest_bit(uint w) { return findLSB(w); }
#endif

// T(s) of a decoded texel: sum_k W_k F_k(s), each F_k restricted to the occupied cells and
// renormalised where the format has bits. The occupied cells are walked as runs of set bits (a run
// crossing the word boundary is taken as two: the sums telescope), so the loop's trip count is the
// number of runs, not 64.
HS_INLINE float dcplus_optical_depth(HS_CDF_PARAM HS_IN(DcPlusTexel) t, int K, uint format, float s) {
  if (!(t.z_max >= t.z_min)) return 0.0f;  // no fragment
  const bool ramp = (format & HS_DCPLUS_RAMP) != 0u;
  float L[HS_MAX_K], R[HS_MAX_K], Fs[HS_MAX_K], total[HS_MAX_K], front[HS_MAX_K];
  HS_FOR_K(k, 0, HS_MAX_K) { L[k] = 0.0f, R[k] = 0.0f, total[k] = 0.0f, front[k] = 0.0f; }
  int n = 0;  // clusters up to the last one with weight (the bins' neighbours, as built)
  HS_FOR_K(k, 0, K) {
    if (t.W[k] > 0.0f) n = k + 1;
  }
  if (ramp && n > 0) cluster_bins(t.mu, t.sigma, n, t.z_min, t.z_max, L, R);
  HS_FOR_K(k, 0, n) { Fs[k] = dcplus_cdf(HS_CDF_ARG ramp, t.mu[k], t.sigma[k], L[k], R[k], s); }
  bool walk[HS_MAX_K];  // the clusters whose masked F needs the occupied runs
  HS_FOR_K(k, 0, HS_MAX_K) { walk[k] = false; }
  if ((format & HS_DCPLUS_OCCUPANCY) != 0u) {
    // Where a Gaussian's CDF is flat: gaussian_cdf is exactly 0 below -kCdfRange and 1 above, so a
    // run wholly outside [lo, hi] adds exactly 0 to the cluster's sums and is skipped (1 % margin
    // over the table's range against rounding; a step at mu where sigma = 0). And with s outside
    // [lo, hi] every run the cluster does walk adds the same to front as to total (s > hi) or 0 to
    // front (s < lo), so its masked F is exactly Fs[k] (1 or 0) and it walks no run at all. The
    // result is the same to the bit; the lookup walks only the runs near s's own clusters.
    float lo[HS_MAX_K], hi[HS_MAX_K];
    HS_FOR_K(k, 0, HS_MAX_K) { lo[k] = 0.0f, hi[k] = 0.0f; }
    bool any = false;
    HS_FOR_K(k, 0, n) {
      const float reach = t.sigma[k] > 0.0f ? 1.01f * kCdfRange * t.sigma[k] : 0.0f;
      lo[k] = t.mu[k] - reach, hi[k] = t.mu[k] + reach;
      walk[k] = ramp || !(s > hi[k] || s < lo[k]);
      any = any || walk[k];
    }
    for (int word = 0; word < (any ? 2 : 0); ++word) {
      uint bits = word == 0 ? t.bits_lo : t.bits_hi;
      while (bits != 0u) {
        const int first = lowest_bit(bits);
        const uint rest = ~(bits >> uint(first));
        const int len = rest == 0u ? 32 - first : lowest_bit(rest);
        bits = len + first >= 32 ? 0u : bits & ~(((1u << uint(len)) - 1u) << uint(first));
        const int j0 = 32 * word + first;
        HS_PRECISE float a = occupancy_edge(format, t.z_min, t.z_max, j0);
        HS_PRECISE float b = occupancy_edge(format, t.z_min, t.z_max, j0 + len);
        HS_FOR_K(k, 0, n) {
          if (walk[k] && (ramp || !(b < lo[k] || a > hi[k]))) {
            const float Fa = dcplus_cdf(HS_CDF_ARG ramp, t.mu[k], t.sigma[k], L[k], R[k], a);
            const float Fb = dcplus_cdf(HS_CDF_ARG ramp, t.mu[k], t.sigma[k], L[k], R[k], b);
            total[k] += Fb - Fa;
            if (s > a) front[k] += (s >= b ? Fb : Fs[k]) - Fa;
          }
        }
      }
    }
  }
  HS_PRECISE float T = 0.0f;
  HS_FOR_K(k, 0, n) {
    const bool masked = (format & HS_DCPLUS_OCCUPANCY) != 0u && walk[k] && total[k] > kDcPlusMinMaskedMass;
    HS_PRECISE float f = masked ? front[k] / total[k] : Fs[k];
    T += t.W[k] * f;
  }
  return T;
}

#if defined(__cplusplus) || defined(HS_DCPLUS_LOOKUP)
// Decodes the texel at `at` (visibility_lookup_shared.h's accessors: HS_TEXEL_WORD reads a word).
HS_INLINE void dcplus_decode(HS_TEXELS at, int K, uint format, HS_OUT(DcPlusTexel) t) {
  t.z_min = uintBitsToFloat(HS_TEXEL_WORD(at, HS_DCPLUS_Z_MIN_AT));
  t.z_max = uintBitsToFloat(HS_TEXEL_WORD(at, HS_DCPLUS_Z_MAX_AT));
  const int c = HS_DCPLUS_CLUSTERS_AT;
  HS_FOR_K(k, 0, HS_MAX_K) { t.mu[k] = 0.0f, t.sigma[k] = 0.0f, t.W[k] = 0.0f; }
  if ((format & HS_DCPLUS_Q16) != 0u) {
    HS_PRECISE float range = t.z_max >= t.z_min ? t.z_max - t.z_min : 0.0f;
    HS_FOR_K(k, 0, K) {
      const uint w = HS_TEXEL_WORD(at, c + k);
      HS_PRECISE float m = t.z_min + from_unorm16(w & 0xffffu) * range;
      t.mu[k] = m;
      HS_PRECISE float sd = from_unorm16(w >> 16) * range;
      t.sigma[k] = sd;
    }
    HS_FOR_K(i, 0, (K + 1) / 2) {
      float a, b;
      unpack_half2(HS_TEXEL_WORD(at, c + K + i), a, b);
      t.W[2 * i] = a;
      if (2 * i + 1 < K) t.W[2 * i + 1] = b;
    }
  } else {
    HS_FOR_K(k, 0, K) {
      t.mu[k] = uintBitsToFloat(HS_TEXEL_WORD(at, c + k));
      t.sigma[k] = uintBitsToFloat(HS_TEXEL_WORD(at, c + K + k));
      t.W[k] = uintBitsToFloat(HS_TEXEL_WORD(at, c + 2 * K + k));
    }
  }
  const bool occupancy = (format & HS_DCPLUS_OCCUPANCY) != 0u;
  t.bits_lo = occupancy ? HS_TEXEL_WORD(at, HS_DCPLUS_BITS_AT(K, format)) : 0u;
  t.bits_hi = occupancy ? HS_TEXEL_WORD(at, HS_DCPLUS_BITS_AT(K, format) + 1) : 0u;
}
#endif

#ifdef __cplusplus
}  // namespace hs::texel
#endif

#endif  // HS_DC_PLUS_SHARED_H
