#include "shadow/visibility_map.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "shadow/baseline_math.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

namespace hs {

void VisibilityMap::set_dom_exponent(float exponent) {
  static_assert(sizeof(dom_layer_end) / sizeof(float) == texel::kMaxK, "a layer end per layer");
  dom_exponent = exponent;
  const texel::DomLayerEnds ends(layers, exponent, 1.0f);
  std::copy(ends.end, ends.end + texel::kMaxK, dom_layer_end);
}

float VisibilityMap::texel_optical_depth(int x, int y, float s) const {
  const size_t texel = size_t(y) * size_t(resolution) + size_t(x);
  if (method == Method::Exact) {
    const uint32_t begin = exact_offsets[texel], end = exact_offsets[texel + 1];
    // T(s) = sum of b over fragments strictly in front of s (eq. 2).
    const auto it = std::lower_bound(exact_depth.begin() + begin, exact_depth.begin() + end, s);
    const size_t n_front = size_t(it - (exact_depth.begin() + begin));
    return n_front == 0 ? 0.0f : exact_optical_depth[begin + n_front - 1];
  }
  const float* t = texels.data() + texel * size_t(stride);
  const TexelLayout lay = texel_layout(method, layers, format, occ_bits);
  const int K = layers;
  switch (method) {
    case Method::Dc:
    case Method::DcFused: return texel::optical_depth_bins(t + lay.left, t + lay.right, lay.bins(t), K, s);
    case Method::Uniform: {
      const float z_min = t[lay.z_min], z_max = t[lay.z_max];
      return z_max >= z_min ? texel::optical_depth_uniform(z_min, z_max, lay.bins(t), K, s) : 0.0f;
    }
    case Method::Osm: return texel::optical_depth_uniform(0.0f, 1.0f, lay.bins(t), K, s);
    case Method::Dom: return texel::optical_depth_dom(t[lay.z_front], lay.bins(t), K, dom_layer_end, s);
    case Method::Depth: return s > t[lay.z_min] ? std::numeric_limits<float>::infinity() : 0.0f;
    case Method::Exact: break;
    case Method::Occ:
      return baseline::occ_optical_depth(t[lay.z_min], t[lay.z_max], lay.bins(t), K, t + lay.bits, lay.occ_bits, s);
    case Method::Avsm: return baseline::avsm_optical_depth(t + lay.node_depth, lay.bins(t), K, s);
    case Method::Moments:
      return baseline::moments_optical_depth(t[lay.z_min], t[lay.z_max], t[lay.weights], t + lay.weights + 1, K,
                                             moment_bias, moment_overestimation, s);
    case Method::Fom:
      return baseline::fom_optical_depth(t[lay.z_min], t[lay.z_max], lay.bins(t), lay.bins(t) + K + 1, K, s);
    case Method::DcPlus: {
      texel::DcPlusTexel c;
      texel::dcplus_decode(t, K, format, c);
      return texel::dcplus_optical_depth(texel::gaussian_cdf_table().value, c, K, format, s);
    }
  }
  return 0.0f;
}

namespace {

// The bilinear filter of evaluated V over a receiver's four texels (lookup::texel_footprint), with
// depth(texel, s) the texel's T(s); `opaque` (null: none) are the meshes' depths, V = 0 behind them.
// exp(-0) is 1 exactly, so texels with nothing in front of the receiver skip the exp.
template <class Depth>
float filtered_transmittance(const LightSample& ls, int resolution, float receiver_bias, const float* opaque,
                             const Depth& depth) {
  const float s = ls.depth - receiver_bias;
  if (!(s > 0.0f)) return 1.0f;  // in front of every caster (or behind a perspective light)
  lookup::TexelFootprint fp;
  if (!lookup::texel_footprint(ls.x, ls.y, resolution, fp)) return 1.0f;
  float v = 0.0f;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int x = fp.x0 + i, y = fp.y0 + j;
      const float w = lookup::footprint_weight(fp, i, j);
      if (w == 0.0f) continue;
      if (!(x >= 0 && y >= 0 && x < resolution && y < resolution)) {
        v += w;
        continue;
      }
      const size_t texel = size_t(y) * size_t(resolution) + size_t(x);
      if (opaque && s > opaque[texel]) continue;  // V = 0
      const float T = depth(texel, s);
      v += w * (T == 0.0f ? 1.0f : std::exp(-T));
    }
  return v;
}

}  // namespace

float VisibilityMap::transmittance(const glm::vec3& p, bool with_opaque) const {
  const float* opaque = with_opaque && !opaque_depth.empty() ? opaque_depth.data() : nullptr;
  return filtered_transmittance(view.project(p), resolution, receiver_bias, opaque, [this](size_t texel, float s) {
    return texel_optical_depth(int(texel % size_t(resolution)), int(texel / size_t(resolution)), s);
  });
}

void VisibilityMap::transmittance(const glm::vec3* points, size_t count, float* out) const {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 4096), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) out[i] = transmittance(points[i]);
  });
}

MapLookup::MapLookup(const VisibilityMap& map)
    : map_(&map),
      resolution_(map.resolution),
      receiver_bias_(map.receiver_bias),
      texels_(map.texels.data()),
      opaque_(map.opaque_depth.empty() ? nullptr : map.opaque_depth.data()),
      cdf_(texel::gaussian_cdf_table().value),
      optical_depth_(&MapLookup::generic_depth),
      transmittance_(&MapLookup::generic_transmittance) {
  if (map.method == Method::DcPlus) {
    switch (map.layers) {
#define HS_DCPLUS_CASE(K) \
  case K: select_dcplus<K>(map.format); break;
      HS_DCPLUS_CASE(1) HS_DCPLUS_CASE(2) HS_DCPLUS_CASE(3) HS_DCPLUS_CASE(4)
      HS_DCPLUS_CASE(5) HS_DCPLUS_CASE(6) HS_DCPLUS_CASE(7) HS_DCPLUS_CASE(8)
#undef HS_DCPLUS_CASE
      default: break;
    }
    return;
  }
  if (map.method != Method::Dc && map.method != Method::DcFused) return;
  switch (map.layers) {
#define HS_BINS_CASE(K)                                 \
  case K:                                               \
    optical_depth_ = &MapLookup::bins_depth<K>;         \
    transmittance_ = &MapLookup::bins_transmittance<K>; \
    bins_k_ = K;                                        \
    break;
    HS_BINS_CASE(1) HS_BINS_CASE(2) HS_BINS_CASE(3) HS_BINS_CASE(4)
    HS_BINS_CASE(5) HS_BINS_CASE(6) HS_BINS_CASE(7) HS_BINS_CASE(8)
#undef HS_BINS_CASE
    default: break;
  }
  static_assert(texel::kMaxK == 8, "a specialisation per K");
}

namespace {

#if defined(__SSE2__)
// texel::optical_depth_bins for K a multiple of 4, four bins an instruction: per bin the same IEEE
// operations (the division, the compares, the clamp's selects, the product) and the same sequential
// sum over k, so the result is equal bit for bit (ShadowMethods.MapLookupMatchesTheMapBitForBit);
// the scalar kernel's divisions were the lookup's largest cost. Lanes of bins with w <= 0 divide by
// zero or less, and the select discards them as the kernel's branch does.
template <int K>
float bins_depth_sse(const float* t, float s) {
  static_assert(K % 4 == 0, "whole vectors of bins");
  const __m128 vs = _mm_set1_ps(s), zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
  float T = 0.0f;
  for (int c = 0; c < K; c += 4) {
    const __m128 L = _mm_loadu_ps(t + HS_BINS_LEFT_AT(K) + c);
    const __m128 R = _mm_loadu_ps(t + HS_BINS_RIGHT_AT(K) + c);
    const __m128 B = _mm_loadu_ps(t + HS_BINS_WEIGHT_AT(K) + c);
    const __m128 w = _mm_sub_ps(R, L);
    const __m128 q = _mm_div_ps(_mm_sub_ps(vs, L), w);
    const __m128 below = _mm_cmplt_ps(q, zero), above = _mm_cmpgt_ps(q, one);
    // f < 0 ? 0 : (f > 1 ? 1 : f)
    const __m128 clamped = _mm_andnot_ps(below, _mm_or_ps(_mm_and_ps(above, one), _mm_andnot_ps(above, q)));
    const __m128 step = _mm_and_ps(_mm_cmpgt_ps(vs, L), one);  // s > L ? 1 : 0
    const __m128 ramp = _mm_cmpgt_ps(w, zero);
    const __m128 f = _mm_or_ps(_mm_and_ps(ramp, clamped), _mm_andnot_ps(ramp, step));
    alignas(16) float bf[4];
    _mm_store_ps(bf, _mm_mul_ps(B, f));
    T += bf[0];
    T += bf[1];
    T += bf[2];
    T += bf[3];
  }
  return T;
}
#endif

// texel::dcplus_decode then texel::dcplus_optical_depth for a format without ramps, with K and the
// format known to the compiler and the clusters decoded from the texel's words into registers: the
// same operations on the same operands, so T(s) is the same float (MapLookup.DcPlusMatchesTheKernelBitForBit).
// What it leaves out adds nothing:
// - Fs of a cluster whose reach [lo, hi] (mu -+ 1.01 kCdfRange sigma, the kernel's) s lies outside:
//   s < lo puts (s - mu) / sigma below -kCdfRange even after rounding, where gaussian_cdf returns
//   exactly 0, and s > hi above kCdfRange, where it returns exactly 1; with sigma = 0 (reach 0) the
//   step's x > mu is s > hi. A NaN bound compares false both ways and takes the table.
// - the occupied runs after the first whose front edge lies beyond every walking cluster's hi: the
//   edges rise with the cell (occupancy_edge is monotonic in j), so the kernel skips those runs for
//   every cluster too.
template <int K, uint32_t kFormat>
float dcplus_depth_words(const float* t, const float* cdf, float s) {
  static_assert((kFormat & HS_DCPLUS_RAMP) == 0u, "ramps take texel::dcplus_optical_depth");
  constexpr bool kOccupancy = (kFormat & HS_DCPLUS_OCCUPANCY) != 0u;
  const float z_min = t[HS_DCPLUS_Z_MIN_AT], z_max = t[HS_DCPLUS_Z_MAX_AT];
  if (!(z_max >= z_min)) return 0.0f;  // no fragment
  constexpr int c = HS_DCPLUS_CLUSTERS_AT;
  float mu[K], sigma[K], W[K];
  if constexpr ((kFormat & HS_DCPLUS_Q16) != 0u) {
    const float range = z_max - z_min;
    for (int k = 0; k < K; ++k) {
      const uint32_t w = texel::floatBitsToUint(t[c + k]);
      mu[k] = z_min + texel::from_unorm16(w & 0xffffu) * range;
      sigma[k] = texel::from_unorm16(w >> 16) * range;
    }
    for (int i = 0; i < (K + 1) / 2; ++i) {
      float a, b;
      texel::unpack_half2(texel::floatBitsToUint(t[c + K + i]), a, b);
      W[2 * i] = a;
      if (2 * i + 1 < K) W[2 * i + 1] = b;
    }
  } else {
    for (int k = 0; k < K; ++k) mu[k] = t[c + k], sigma[k] = t[c + K + k], W[k] = t[c + 2 * K + k];
  }
  int n = 0;  // clusters up to the last one with weight, as the kernel takes
  for (int k = 0; k < K; ++k)
    if (W[k] > 0.0f) n = k + 1;
  float Fs[K], lo[K], hi[K];
  uint32_t walk = 0;  // the clusters s lies within the reach of: the kernel's walk[k]
  float hi_max = -std::numeric_limits<float>::infinity();
  for (int k = 0; k < n; ++k) {
    const float reach = sigma[k] > 0.0f ? 1.01f * texel::kCdfRange * sigma[k] : 0.0f;
    lo[k] = mu[k] - reach, hi[k] = mu[k] + reach;
    if (s > hi[k]) {
      Fs[k] = 1.0f;
    } else if (s < lo[k]) {
      Fs[k] = 0.0f;
    } else {
      Fs[k] = texel::dcplus_cdf(cdf, false, mu[k], sigma[k], 0.0f, 0.0f, s);
      walk |= 1u << k;
      if (!(hi[k] <= hi_max)) hi_max = hi[k] == hi[k] ? hi[k] : std::numeric_limits<float>::infinity();
    }
  }
  float total[K], front[K];
  for (int k = 0; k < K; ++k) total[k] = 0.0f, front[k] = 0.0f;
  if constexpr (kOccupancy) {
    const uint32_t words[2] = {texel::floatBitsToUint(t[HS_DCPLUS_BITS_AT(K, kFormat)]),
                               texel::floatBitsToUint(t[HS_DCPLUS_BITS_AT(K, kFormat) + 1])};
    for (int word = 0; word < (walk != 0u ? 2 : 0); ++word) {
      uint32_t bits = words[word];
      while (bits != 0u) {  // the kernel's runs
        const int first = texel::lowest_bit(bits);
        const uint32_t rest = ~(bits >> uint32_t(first));
        const int len = rest == 0u ? 32 - first : texel::lowest_bit(rest);
        bits = len + first >= 32 ? 0u : bits & ~(((1u << uint32_t(len)) - 1u) << uint32_t(first));
        const int j0 = 32 * word + first;
        const float a = texel::occupancy_edge(kFormat, z_min, z_max, j0);
        if (a > hi_max) {  // this run and every later one lie behind every walking cluster
          word = 2;
          break;
        }
        const float b = texel::occupancy_edge(kFormat, z_min, z_max, j0 + len);
        for (int k = 0; k < n; ++k) {
          if ((walk >> k & 1u) != 0u && !(b < lo[k] || a > hi[k])) {
            const float Fa = texel::dcplus_cdf(cdf, false, mu[k], sigma[k], 0.0f, 0.0f, a);
            const float Fb = texel::dcplus_cdf(cdf, false, mu[k], sigma[k], 0.0f, 0.0f, b);
            total[k] += Fb - Fa;
            if (s > a) front[k] += (s >= b ? Fb : Fs[k]) - Fa;
          }
        }
      }
    }
  }
  float T = 0.0f;
  for (int k = 0; k < n; ++k) {
    const bool masked = kOccupancy && (walk >> k & 1u) != 0u && total[k] > texel::kDcPlusMinMaskedMass;
    const float f = masked ? front[k] / total[k] : Fs[k];
    T += W[k] * f;
  }
  return T;
}

}  // namespace

// The same kernel and operands as texel_optical_depth's dc case, with K known to the compiler.
template <int K>
float MapLookup::bins_depth(size_t texel, float s) const {
  const float* t = texels_ + texel * size_t(HS_BINS_STRIDE(K));
#if defined(__SSE2__)
  if constexpr (K % 4 == 0) return bins_depth_sse<K>(t, s);
#endif
  return texel::optical_depth_bins(t + HS_BINS_LEFT_AT(K), t + HS_BINS_RIGHT_AT(K), t + HS_BINS_WEIGHT_AT(K), K, s);
}

float MapLookup::generic_depth(size_t texel, float s) const {
  return map_->texel_optical_depth(int(texel % size_t(resolution_)), int(texel / size_t(resolution_)), s);
}

template <int K>
float MapLookup::bins_transmittance(const LightSample& ls, bool with_opaque) const {
  return filtered_transmittance(ls, resolution_, receiver_bias_, with_opaque ? opaque_ : nullptr,
                                [this](size_t texel, float s) { return bins_depth<K>(texel, s); });
}

template <int K, uint32_t kFormat>
float MapLookup::dcplus_depth(size_t texel, float s) const {
  return dcplus_depth_words<K, kFormat>(texels_ + texel * size_t(HS_DCPLUS_STRIDE(K, kFormat)), cdf_, s);
}

template <int K, uint32_t kFormat>
float MapLookup::dcplus_transmittance(const LightSample& ls, bool with_opaque) const {
  return filtered_transmittance(ls, resolution_, receiver_bias_, with_opaque ? opaque_ : nullptr,
                                [this](size_t texel, float s) { return dcplus_depth<K, kFormat>(texel, s); });
}

// The formats without ramps (front cells only with occupancy); the others keep the generic lookup.
template <int K>
void MapLookup::select_dcplus(uint32_t format) {
  switch (format) {
#define HS_DCPLUS_FORMAT_CASE(F)                           \
  case F:                                                  \
    optical_depth_ = &MapLookup::dcplus_depth<K, F>;       \
    transmittance_ = &MapLookup::dcplus_transmittance<K, F>; \
    dcplus_k_ = K;                                         \
    dcplus_format_ = F;                                    \
    break;
    HS_DCPLUS_FORMAT_CASE(0u)
    HS_DCPLUS_FORMAT_CASE(HS_DCPLUS_Q16)
    HS_DCPLUS_FORMAT_CASE(HS_DCPLUS_OCCUPANCY)
    HS_DCPLUS_FORMAT_CASE(HS_DCPLUS_OCCUPANCY | HS_DCPLUS_Q16)
    HS_DCPLUS_FORMAT_CASE(HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS)
    HS_DCPLUS_FORMAT_CASE(HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS | HS_DCPLUS_Q16)
#undef HS_DCPLUS_FORMAT_CASE
    default: break;
  }
}

float MapLookup::generic_transmittance(const LightSample& ls, bool with_opaque) const {
  return filtered_transmittance(ls, resolution_, receiver_bias_, with_opaque ? opaque_ : nullptr,
                                [this](size_t texel, float s) { return generic_depth(texel, s); });
}

}  // namespace hs
