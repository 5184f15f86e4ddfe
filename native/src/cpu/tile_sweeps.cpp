// cpu/tile_sweeps.h with Highway. A vector holds N consecutive texels of the tile (a row of 16 with
// AVX-512, half a row with AVX2), or for dc-plus N consecutive slots of its texels ordered by
// fragment count; step j gathers fragment j of every lane's texel, lanes whose texel has fewer
// fragments idle (neighbouring texels have similar counts, slots closer ones). Every lane does the
// scalar loop's operations on its own texel in the same order: a sum is only ever replaced by
// itself plus the same term, or kept (IfThenElse), so it is the scalar sum to the bit.
#include "cpu/tile_sweeps.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <type_traits>

#include "core/error.h"
#include "cpu/segment_raster.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/tile_sweeps.cpp"
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3
#endif
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace hs::cpu {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

constexpr int kTexels = kTileSize * kTileSize;
// Before a loop over the clusters: unrolled early, so that arrays of vectors indexed by it become
// registers (unrolled late, GCC kept the sums' stack home and stored all 24 at every step).
// Clang warns where it cannot honour the pragma; its builds (fuzz, sanitizers) are not timed.
#if defined(__clang__)
#define HS_UNROLL_K
#else
#define HS_UNROLL_K _Pragma("GCC unroll 8")
#endif
constexpr int kMaxK = 8;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using MF = hn::Mask<DF>;

// One vector of texels [l0, l0 + N): each lane's first fragment and fragment count, and the most
// fragments of any lane (the steps the vector takes).
struct Lanes {
  VI begin, count;
  size_t row = 0;     // interleaved: the vector's first row
  uint32_t most = 0;  // unsigned, as the steps below: no signed overflow for the compiler to reason from
};
HWY_INLINE Lanes lanes_at(const TexelRuns& runs, int l0) {
  const DI di;
  const int N = int(hn::Lanes(di));
  HWY_ALIGN int32_t begin[HWY_MAX_BYTES / 4], count[HWY_MAX_BYTES / 4];
  Lanes s;
  for (int i = 0; i < N; ++i) {
    begin[i] = int32_t(runs.begin[l0 + i]);
    count[i] = int32_t(runs.begin[l0 + i + 1] - runs.begin[l0 + i]);
    s.most = std::max(s.most, uint32_t(count[i]));
  }
  s.begin = hn::Load(di, begin);
  s.count = hn::Load(di, count);
  if (runs.lanes) {
    if (runs.lanes != N) fail(Status::Internal, "tile sweeps: interleaved for another vector width");
    s.row = runs.row[l0 / N];
  }
  return s;
}

// Fragment j of every lane's texel; lanes past their count read fragment 0 of the tile (a real
// one: the tile has fragments when any lane steps) and must be masked by `active`.
struct Step {
  VF d, b;
  MF active;
};
HWY_INLINE Step step_at(const TexelRuns& runs, const Lanes& s, uint32_t j) {
  const DF df;
  const DI di;
  const auto active = hn::Lt(hn::Set(di, int32_t(j)), s.count);
  // In unsigned arithmetic: signed overflow, impossible here, would let the compiler assume things.
  if (runs.lanes) {
    const size_t at = (s.row + j) * hn::Lanes(df);
    return {hn::LoadU(df, runs.depth + at), hn::LoadU(df, runs.b + at), hn::RebindMask(df, active)};
  }
  const hn::RebindToUnsigned<DF> du;
  const VI index = hn::IfThenElseZero(active, hn::BitCast(di, hn::Add(hn::BitCast(du, s.begin), hn::Set(du, uint32_t(j)))));
  return {hn::GatherIndex(df, runs.depth, index), hn::GatherIndex(df, runs.b, index), hn::RebindMask(df, active)};
}

// Per-texel arrays of `stride` floats: element k of each lane's texel, and back.
HWY_INLINE VF load_strided(const float* base, int l0, int stride, int k) {
  const DF df;
  const DI di;
  return hn::GatherIndex(df, base + size_t(l0) * size_t(stride) + size_t(k), hn::Mul(hn::Iota(di, 0), hn::Set(di, stride)));
}
HWY_INLINE void store_strided(VF v, float* base, int l0, int stride, int k) {
  const DF df;
  HWY_ALIGN float lane[HWY_MAX_BYTES / 4];
  hn::Store(v, df, lane);
  for (size_t i = 0; i < hn::Lanes(df); ++i) base[(size_t(l0) + i) * size_t(stride) + size_t(k)] = lane[i];
}

// Clusters per lane: n[l], or K.
HWY_INLINE VI clusters_at(const uint8_t* n, int l0, int K) {
  const DI di;
  if (!n) return hn::Set(di, K);
  HWY_ALIGN int32_t v[HWY_MAX_BYTES / 4];
  for (size_t i = 0; i < hn::Lanes(di); ++i) v[i] = n[size_t(l0) + i];
  return hn::Load(di, v);
}

// texel::nearest_centre(c, n, d) per lane: the first k < n of least |d - c[k]|.
template <int KM>
HWY_INLINE VI nearest(const VF* c, int K, VI n, VF d) {
  const DF df;
  const DI di;
  VI best = hn::Zero(di);
  VF best_dist = hn::Abs(hn::Sub(d, c[0]));
  HS_UNROLL_K
  for (int k = 1; k < KM; ++k) {
    if (k >= K) break;
    const VF dist = hn::Abs(hn::Sub(d, c[k]));
    const MF closer = hn::And(hn::Lt(dist, best_dist), hn::RebindMask(df, hn::Lt(hn::Set(di, k), n)));
    best = hn::IfThenElse(hn::RebindMask(di, closer), hn::Set(di, k), best);
    best_dist = hn::IfThenElse(closer, dist, best_dist);
  }
  return best;
}

// nearest() where the centres past each lane's n are NaN (never closer), as one mask per cluster:
// hit[k] holds the `active` lanes whose nearest centre is k, and *centre that centre. The scan
// moves a lane's nearest to k where k is closer than all before it, so its nearest is the last
// such k (0 if none): the masks are taken from the back, with no index to compare per cluster.
template <int KM>
HWY_INLINE void nearest_hits(const VF* c, int K, VF d, MF active, MF* hit, VF* centre) {
  const DF df;
  MF closer[KM];
  HS_UNROLL_K
  for (int k = 0; k < KM; ++k) closer[k] = hit[k] = hn::Lt(hn::Zero(df), hn::Zero(df));  // past K: none
  VF best_dist = hn::Abs(hn::Sub(d, c[0]));
  VF best_c = c[0];
  HS_UNROLL_K
  for (int k = 1; k < KM; ++k) {
    if (k >= K) break;
    const VF dist = hn::Abs(hn::Sub(d, c[k]));
    closer[k] = hn::Lt(dist, best_dist);
    best_dist = hn::IfThenElse(closer[k], dist, best_dist);
    best_c = hn::IfThenElse(closer[k], c[k], best_c);
  }
  *centre = best_c;
  MF taken = hn::Not(active);  // lanes whose nearest lies further on, or inactive
  HS_UNROLL_K
  for (int k = KM - 1; k >= 1; --k) {
    if (k >= K) continue;
    hit[k] = hn::AndNot(taken, closer[k]);
    taken = hn::Or(taken, closer[k]);
  }
  hit[0] = hn::Not(taken);
}

// One step's terms about each lane's nearest centre, b d (Means), or r = d - that centre with b r
// (and (b r) r: Moments) or (b r) r (Spread), the scalar macros' products, each added only to the
// sums of the cluster that is nearest.
template <int KM, ClusterSums kWhat>
HWY_INLINE void add_to_nearest(const VF* c, int K, const Step& f, VF* W, VF* A, VF* Q) {
  const DF df;
  VF centre;
  MF hits[KM];
  nearest_hits<KM>(c, K, f.d, f.active, hits, &centre);
  VF term_a, term_q = hn::Zero(df);
  if constexpr (kWhat == ClusterSums::Means) {
    term_a = hn::Mul(f.b, f.d);
  } else {
    const VF r = hn::Sub(f.d, centre);
    const VF br = hn::Mul(f.b, r);
    if constexpr (kWhat == ClusterSums::Moments) {
      term_a = br, term_q = hn::Mul(br, r);
    } else if constexpr (kWhat == ClusterSums::Offsets) {
      term_a = br;
    } else {
      term_a = hn::Mul(br, r);
    }
  }
  HS_UNROLL_K
  for (int k = 0; k < KM; ++k) {
    if (k >= K) break;
    W[k] = hn::IfThenElse(hits[k], hn::Add(W[k], f.b), W[k]);
    A[k] = hn::IfThenElse(hits[k], hn::Add(A[k], term_a), A[k]);
    if constexpr (kWhat == ClusterSums::Moments) Q[k] = hn::IfThenElse(hits[k], hn::Add(Q[k], term_q), Q[k]);
  }
}

HWY_INLINE MF lane_is(VI best, int k, MF active) {
  const DF df;
  return hn::And(hn::RebindMask(df, hn::Eq(best, hn::Set(DI(), k))), active);
}

void DepthRange(const TexelRuns& runs, float* z_min, float* z_max) {
  const DF df;
  const int N = int(hn::Lanes(df));
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    VF lo = hn::Set(df, kNoFragmentDepth), hi = hn::Set(df, -1.0f);
    for (uint32_t j = 0; j < s.most; ++j) {
      const Step f = step_at(runs, s, j);
      // std::min(lo, d) and std::max(hi, d): d < lo ? d : lo, hi < d ? d : hi.
      lo = hn::IfThenElse(hn::And(hn::Lt(f.d, lo), f.active), f.d, lo);
      hi = hn::IfThenElse(hn::And(hn::Lt(hi, f.d), f.active), f.d, hi);
    }
    hn::StoreU(lo, df, z_min + l0);
    hn::StoreU(hi, df, z_max + l0);
  }
}

// texel::uniform_bin(lo, hi, N, d) per lane: int((d - lo) / (hi - lo) * N) clamped to [0, N), 0
// where !(hi > lo).
HWY_INLINE VI uniform_bin(VF lo, VF hi, int N, VF d) {
  const DF df;
  const DI di;
  const VF x = hn::Mul(hn::Div(hn::Sub(d, lo), hn::Sub(hi, lo)), hn::Set(df, float(N)));
  const VI j = hn::Min(hn::Max(hn::ConvertTo(di, x), hn::Zero(di)), hn::Set(di, N - 1));
  return hn::IfThenElseZero(hn::RebindMask(di, hn::Lt(lo, hi)), j);
}

// uniform_bin(0, 1, N, d), the global-depth slice: (d - 0) / (1 - 0) is d to the bit (x - 0 and
// x / 1 are exact in IEEE arithmetic, NaN stays NaN), so the division per fragment is left out.
HWY_INLINE VI unit_bin(int N, VF d) {
  const DF df;
  const DI di;
  const VI j = hn::ConvertTo(di, hn::Mul(hn::Sub(d, hn::Zero(df)), hn::Set(df, float(N))));
  return hn::Min(hn::Max(j, hn::Zero(di)), hn::Set(di, N - 1));
}

// dc-plus's occupancy bits of one texel per lane, two words of 32 cells.
struct Occupancy {
  const float *z_min, *z_max, *threshold;
  uint32_t* bits;
  bool front_cells;  // texel::occupancy_front_cell's cells, else uniform_bin's
};

// texel::occupancy_front_cell per lane: the same operations in the same order.
HWY_INLINE VI front_cell(VF lo, VF hi, VF d) {
  const DF df;
  const DI di;
  const VF u = hn::Min(hn::Max(hn::Div(hn::Sub(d, lo), hn::Sub(hi, lo)), hn::Zero(df)), hn::Set(df, 1.0f));
  const VF r = hn::Sqrt(hn::Add(hn::Set(df, 1.0f), hn::Mul(hn::Set(df, texel::kDcPlusFrontA), u)));
  const VF x = hn::Mul(hn::Sub(r, hn::Set(df, 1.0f)), hn::Set(df, float(texel::kDcPlusCells) / texel::kDcPlusFrontP));
  const VI j = hn::Min(hn::ConvertTo(di, x), hn::Set(di, texel::kDcPlusCells - 1));
  return hn::IfThenElseZero(hn::RebindMask(di, hn::Lt(lo, hi)), j);
}

#if HWY_TARGET <= HWY_AVX3
// A 16 x 16 transpose of 32-bit lanes: t[i] lane w = v[w] lane i (32-bit, then 64-bit unpacks
// within 128-bit blocks, then the blocks). Where a texel is 16 words, this turns 16 texels into
// one vector per word and back with 64 shuffles, instead of 16 gathers or 256 scalar stores.
template <class V>
HWY_INLINE void transpose16(const V* v, V* t) {
  __m512i c[4][4];  // c[g][m], block b: words 4g..4g+3 of texel 4b + m
  for (int g = 0; g < 4; ++g) {
    const __m512i a = _mm512_castps_si512(hn::BitCast(DF(), v[4 * g]).raw);
    const __m512i b = _mm512_castps_si512(hn::BitCast(DF(), v[4 * g + 1]).raw);
    const __m512i e = _mm512_castps_si512(hn::BitCast(DF(), v[4 * g + 2]).raw);
    const __m512i f = _mm512_castps_si512(hn::BitCast(DF(), v[4 * g + 3]).raw);
    const __m512i lo01 = _mm512_unpacklo_epi32(a, b), hi01 = _mm512_unpackhi_epi32(a, b);
    const __m512i lo23 = _mm512_unpacklo_epi32(e, f), hi23 = _mm512_unpackhi_epi32(e, f);
    c[g][0] = _mm512_unpacklo_epi64(lo01, lo23);
    c[g][1] = _mm512_unpackhi_epi64(lo01, lo23);
    c[g][2] = _mm512_unpacklo_epi64(hi01, hi23);
    c[g][3] = _mm512_unpackhi_epi64(hi01, hi23);
  }
  const hn::DFromV<V> d;
  const auto out = [&](__m512i x) { return hn::BitCast(d, VF{_mm512_castsi512_ps(x)}); };
  for (int m = 0; m < 4; ++m) {  // texel 4 b + m: block g from c[g][m]'s block b
    const __m512i p0 = _mm512_shuffle_i32x4(c[0][m], c[1][m], 0x44), p1 = _mm512_shuffle_i32x4(c[0][m], c[1][m], 0xee);
    const __m512i p2 = _mm512_shuffle_i32x4(c[2][m], c[3][m], 0x44), p3 = _mm512_shuffle_i32x4(c[2][m], c[3][m], 0xee);
    t[0 + m] = out(_mm512_shuffle_i32x4(p0, p2, 0x88));
    t[4 + m] = out(_mm512_shuffle_i32x4(p0, p2, 0xdd));
    t[8 + m] = out(_mm512_shuffle_i32x4(p1, p3, 0x88));
    t[12 + m] = out(_mm512_shuffle_i32x4(p1, p3, 0xdd));
  }
}
#endif

// texel::lloyd_update per lane from a vector's sums W, M, Q about the centres c: the lanes' n
// clusters in `clusters` (stride 3 K: mu, sigma, W) and their count in n_of. Slots s >= n keep
// what they held, as in the scalar update; a texel with n = 0 is left as it was. kSpreads false:
// no Q, the kept clusters' sigma 0 (a step whose spreads the next one overwrites, tile_sweeps.h).
template <int KM, bool kSpreads>
HWY_INLINE void LloydUpdate(const VF* W, const VF* M, const VF* Q, const VF* c, int K, VI n, float* clusters, int l0,
                            uint8_t* n_of) {
  const DF df;
  const DI di;
  const int stride = 3 * K;
  const VF zero = hn::Zero(df);
  VF mu[KM], sd[KM], w[KM];
  HS_UNROLL_K
  for (int s = 0; s < KM; ++s) mu[s] = sd[s] = w[s] = zero;  // past K unused: no warning
  const MF any_cluster = hn::RebindMask(df, hn::Lt(hn::Zero(di), n));  // the lanes written back
  HS_UNROLL_K
  for (int s = 0; s < KM; ++s) {
    if (s >= K) break;
    // s >= n > 0: the slot keeps what it held (read only where a lane has such a slot).
    const MF keep = hn::AndNot(hn::RebindMask(df, hn::Lt(hn::Set(di, s), n)), any_cluster);
    if (hn::AllFalse(df, keep)) continue;
    mu[s] = hn::IfThenElseZero(keep, load_strided(clusters, l0, stride, s));
    sd[s] = hn::IfThenElseZero(keep, load_strided(clusters, l0, stride, K + s));
    w[s] = hn::IfThenElseZero(keep, load_strided(clusters, l0, stride, 2 * K + s));
  }
  VI m = hn::Zero(di);
  HS_UNROLL_K
  for (int k = 0; k < KM; ++k) {
    if (k >= K) break;
    const MF valid = hn::And(hn::RebindMask(df, hn::Lt(hn::Set(di, k), n)), hn::Gt(W[k], zero));
    if (hn::AllFalse(df, valid)) continue;
    // The scalar update's operations in its order; lanes without weight divide by 0 unused.
    const VF mean_offset = hn::Div(M[k], W[k]);
    const VF mean = hn::Add(c[k], mean_offset);
    VF sigma = zero;
    if constexpr (kSpreads) {
      const VF variance = hn::Sub(hn::Div(Q[k], W[k]), hn::Mul(mean_offset, mean_offset));
      sigma = hn::Sqrt(hn::IfThenElse(hn::Lt(zero, variance), variance, zero));  // max(0, v)
    }
    HS_UNROLL_K
    for (int s = 0; s <= k; ++s) {
      const MF at = hn::And(valid, hn::RebindMask(df, hn::Eq(m, hn::Set(di, s))));
      mu[s] = hn::IfThenElse(at, mean, mu[s]);
      if constexpr (kSpreads) sd[s] = hn::IfThenElse(at, sigma, sd[s]);
      w[s] = hn::IfThenElse(at, W[k], w[s]);
    }
    m = hn::Add(m, hn::IfThenElseZero(hn::RebindMask(di, valid), hn::Set(di, 1)));
  }
  // Back to the texels with clusters only (n = 0: left as they were), texel by texel.
  HWY_ALIGN float out[3 * KM][HWY_MAX_BYTES / 4];
  HS_UNROLL_K
  for (int s = 0; s < KM; ++s) {
    if (s >= K) break;
    hn::Store(mu[s], df, out[s]);
    hn::Store(sd[s], df, out[K + s]);
    hn::Store(w[s], df, out[2 * K + s]);
  }
  HWY_ALIGN int32_t lane[HWY_MAX_BYTES / 4];
  hn::Store(m, di, lane);
#if HWY_TARGET <= HWY_AVX3
  if constexpr (KM == kMaxK) if (K == kMaxK) {  // 16 texels of 24 floats: floats 0..15 and 8..23 transposed
    VF slots[3 * KM], low[16], high[16];
    for (int s = 0; s < KM; ++s) slots[s] = mu[s], slots[K + s] = sd[s], slots[2 * K + s] = w[s];
    transpose16(slots, low);
    transpose16(slots + 8, high);
    for (int i = 0; i < 16; ++i) {
      const size_t l = size_t(l0) + size_t(i);
      if (!n_of[l]) continue;
      n_of[l] = uint8_t(lane[i]);
      float* const texel = clusters + l * size_t(stride);
      hn::StoreU(low[i], df, texel);
      hn::StoreU(high[i], df, texel + 8);
    }
    return;
  }
#endif
  for (size_t i = 0; i < hn::Lanes(di); ++i) {
    const size_t l = size_t(l0) + i;
    if (!n_of[l]) continue;
    n_of[l] = uint8_t(lane[i]);
    float* const texel = clusters + l * size_t(stride);
    for (int j = 0; j < stride; ++j) texel[j] = out[j][i];
  }
}

// kUpdate: the sums are not stored but turned into the clusters at once (LloydUpdate), written
// over the centres (`update`, stride 3 K) with the counts in `n_update`.
// kExact: K is KM, a constant, so that every loop over the clusters unrolls and the sums stay in
// registers (with K only bounded by KM they went through the stack).
template <int KM, bool kExact, ClusterSums kWhat, bool kBits = false, bool kUpdate = false>
void NearestSumsK(const TexelRuns& runs, int K_of, const float* centres, int centre_stride, const uint8_t* n_of,
                  float* sums, const Occupancy* occ = nullptr, float* update = nullptr, uint8_t* n_update = nullptr) {
  const int K = kExact ? KM : K_of;
  const DF df;
  const DI di;
  const hn::RebindToUnsigned<DF> du;
  using VU = hn::Vec<decltype(du)>;
  const int N = int(hn::Lanes(df));
  const int acc = kWhat == ClusterSums::Moments ? 3 : 2;
  const int stride = acc * K;
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    VF W[KM], A[KM], Q[KM], c[KM];
    HS_UNROLL_K
    for (int k = 0; k < KM; ++k) W[k] = A[k] = Q[k] = c[k] = hn::Zero(df);
    VU word0 = hn::Zero(du), word1 = hn::Zero(du);
    VI n = hn::Zero(di);
    if (s.most > 0) {
      n = clusters_at(n_of, l0, K);
      // Centres k >= n (k > 0) NaN: a distance to one is NaN, never closer, so the search below
      // needs no per-cluster mask of n (the update reads c[k] only where k < n).
      const VF nan = hn::BitCast(df, hn::Set(di, 0x7fc00000));
      VF loaded[16];
      HS_UNROLL_K
      for (int k = 0; k < KM; ++k) loaded[k] = hn::Zero(df);  // past K unused: no warning
#if HWY_TARGET <= HWY_AVX3
      if (K == kMaxK && centre_stride >= 16) {  // dc-plus's: 16 texels' first 16 floats transposed, not 8 gathers
        VF rows[16];
        for (int r = 0; r < 16; ++r) rows[r] = hn::LoadU(df, centres + size_t(l0 + r) * size_t(centre_stride));
        transpose16(rows, loaded);
      } else
#endif
      {
        HS_UNROLL_K
        for (int k = 0; k < KM; ++k) {
          if (k >= K) break;
          loaded[k] = load_strided(centres, l0, centre_stride, k);
        }
      }
      c[0] = loaded[0];
      HS_UNROLL_K
      for (int k = 1; k < KM; ++k) {
        if (k >= K) break;
        c[k] = hn::IfThenElse(hn::RebindMask(df, hn::Lt(hn::Set(di, k), n)), loaded[k], nan);
      }
      VF lo = hn::Zero(df), hi = hn::Zero(df), threshold = hn::Zero(df);
      if constexpr (kBits) {
        lo = hn::LoadU(df, occ->z_min + l0), hi = hn::LoadU(df, occ->z_max + l0);
        threshold = hn::LoadU(df, occ->threshold + l0);
      }
      for (uint32_t j = 0; j < s.most; ++j) {
        const Step f = step_at(runs, s, j);
        if constexpr (kBits) {
          const auto set = hn::RebindMask(di, hn::And(hn::Gt(f.b, threshold), f.active));
          // The cell (a division, and a sqrt for front cells) only for a step that sets a bit.
          if (!hn::AllFalse(di, set)) {
            const VI cell = occ->front_cells ? front_cell(lo, hi, f.d) : uniform_bin(lo, hi, texel::kDcPlusCells, f.d);
            const VU bit = hn::Set(du, 1u) << hn::BitCast(du, hn::And(cell, hn::Set(di, 31)));
            const auto high = hn::Gt(cell, hn::Set(di, 31));
            word0 = hn::Or(word0, hn::BitCast(du, hn::IfThenElseZero(hn::AndNot(high, set), hn::BitCast(di, bit))));
            word1 = hn::Or(word1, hn::BitCast(du, hn::IfThenElseZero(hn::And(high, set), hn::BitCast(di, bit))));
          }
        }
        add_to_nearest<KM, kWhat>(c, K, f, W, A, Q);
      }
    }
    if (s.most == 0) continue;  // no texel of the vector has fragments: the callers skip them
    if constexpr (kUpdate) {
      LloydUpdate<KM, kWhat == ClusterSums::Moments>(W, A, Q, c, K, n, update, l0, n_update);
    } else {
      HS_UNROLL_K
      for (int k = 0; k < KM; ++k) {
        if (k >= K) break;
        store_strided(W[k], sums, l0, stride, k);
        store_strided(A[k], sums, l0, stride, K + k);
        if (kWhat == ClusterSums::Moments) store_strided(Q[k], sums, l0, stride, 2 * K + k);
      }
    }
    if constexpr (kBits) {
      HWY_ALIGN uint32_t w0[HWY_MAX_BYTES / 4], w1[HWY_MAX_BYTES / 4];
      hn::Store(word0, du, w0);
      hn::Store(word1, du, w1);
      for (size_t i = 0; i < hn::Lanes(du); ++i)
        occ->bits[2 * (size_t(l0) + i)] = w0[i], occ->bits[2 * (size_t(l0) + i) + 1] = w1[i];
    }
  }
}

void LloydStep(const TexelRuns& runs, int K, float* clusters, uint8_t* n, const float* z_min, const float* z_max,
               const float* threshold, uint32_t* bits, bool front_cells, bool spreads) {
  // The centres are read before a vector's clusters are written, each vector its own texels.
  // K = 4 and 8 (dc-plus's default) as constants, as in NearestSums.
  const Occupancy occ{z_min, z_max, threshold, bits, front_cells};
  const int stride = 3 * K;
  const auto step = [&](auto kernel) { kernel(runs, K, clusters, stride, n, nullptr, bits ? &occ : nullptr, clusters, n); };
  const auto sums = [&](auto what) {
    constexpr ClusterSums kWhat = decltype(what)::value;
    if (bits) {
      if (K == 4) return step(NearestSumsK<4, true, kWhat, true, true>);
      if (K == kMaxK) return step(NearestSumsK<kMaxK, true, kWhat, true, true>);
      return step(NearestSumsK<kMaxK, false, kWhat, true, true>);
    }
    if (K == 4) return step(NearestSumsK<4, true, kWhat, false, true>);
    if (K == kMaxK) return step(NearestSumsK<kMaxK, true, kWhat, false, true>);
    return step(NearestSumsK<kMaxK, false, kWhat, false, true>);
  };
  if (spreads) return sums(std::integral_constant<ClusterSums, ClusterSums::Moments>());
  return sums(std::integral_constant<ClusterSums, ClusterSums::Offsets>());
}

// The slice sums of one vector whose fragments all fall in slices [j_lo, j_lo + R): slice j_lo + r
// of every lane in a register, the adds in fragment order as the scatter's (0 + b is b, so the
// same sums to the bit). False, with nothing written, where a fragment's slice lies outside (a NaN
// depth, which min and max skip): the caller adds that vector lane by lane instead.
template <int R>
HWY_INLINE bool SliceSums(const TexelRuns& runs, const Lanes& s, int N, int j_lo, int span, float* hist, int l0) {
  const DF df;
  const DI di;
  const hn::RebindToUnsigned<DI> du;
  VF acc[R];
  for (int r = 0; r < R; ++r) acc[r] = hn::Zero(df);
  const VI first = hn::Set(di, j_lo);
  auto miss = hn::Lt(hn::Zero(di), hn::Zero(di));
  for (uint32_t j = 0; j < s.most; ++j) {
    const Step f = step_at(runs, s, j);
    const VI rel = hn::Sub(unit_bin(N, f.d), first);
    const auto active = hn::RebindMask(di, f.active);
    miss = hn::Or(miss, hn::And(active, hn::RebindMask(di, hn::Lt(hn::Set(du, uint32_t(span - 1)), hn::BitCast(du, rel)))));
    for (int r = 0; r < R; ++r) {
      const MF hit = hn::And(hn::RebindMask(df, hn::Eq(rel, hn::Set(di, r))), f.active);
      acc[r] = hn::IfThenElse(hit, hn::Add(acc[r], f.b), acc[r]);
    }
  }
  if (!hn::AllFalse(di, miss)) return false;
  for (int r = 0; r < R; ++r) {
    if (r >= span) break;
    hn::StoreU(acc[r], df, hist + size_t(j_lo + r) * kTexels + size_t(l0));
  }
  return true;
}

void RangeAndSlices(const TexelRuns& runs, float* z_min, float* z_max, float* b_max, int N, float* hist) {
  const DF df;
  const DI di;
  const int L = int(hn::Lanes(df));
  const VF zero = hn::Zero(df);
  for (int l0 = 0; l0 < kTexels; l0 += L) {
    const Lanes s = lanes_at(runs, l0);
    VF lo = hn::Set(df, kNoFragmentDepth), hi = hn::Set(df, -1.0f), top = zero;
    for (uint32_t j = 0; j < s.most; ++j) {
      const Step f = step_at(runs, s, j);
      // std::min, std::max as in the scalar loop: d < lo ? d : lo, hi < d ? d : hi, top < b ? b : top.
      lo = hn::IfThenElse(hn::And(hn::Lt(f.d, lo), f.active), f.d, lo);
      hi = hn::IfThenElse(hn::And(hn::Lt(hi, f.d), f.active), f.d, hi);
      top = hn::IfThenElse(hn::And(hn::Lt(top, f.b), f.active), f.b, top);
    }
    hn::StoreU(lo, df, z_min + l0);
    hn::StoreU(hi, df, z_max + l0);
    hn::StoreU(top, df, b_max + l0);
    if (!N || s.most == 0) continue;
    // The slices quantile_centres reads: [j_lo, j_hi] over the lanes with fragments (every
    // fragment's slice lies between its texel's z_min's and z_max's, uniform_bin being monotonic).
    // A few of them are summed in registers, a second walk over the vector's fragments (still in
    // L1): a gather and a scatter a step cost more than a compare and an add per slice.
    const MF has = hn::Ge(hi, lo);
    const int j_lo = hn::GetLane(hn::MinOfLanes(di, hn::IfThenElse(hn::RebindMask(di, has), unit_bin(N, lo), hn::Set(di, N))));
    const int j_hi = hn::GetLane(hn::MaxOfLanes(di, hn::IfThenElse(hn::RebindMask(di, has), unit_bin(N, hi), hn::Set(di, -1))));
    const int span = j_hi - j_lo + 1;
    if (span > 0 && span <= 4 && SliceSums<4>(runs, s, N, j_lo, span, hist, l0)) continue;
    if (span > 4 && span <= 8 && SliceSums<8>(runs, s, N, j_lo, span, hist, l0)) continue;
    if (span > 8 && span <= 16 && SliceSums<16>(runs, s, N, j_lo, span, hist, l0)) continue;
    // Many slices (or a NaN depth): every slice zeroed and each fragment's added where it lies,
    // each lane its own texel's slices, so no two lanes meet. Lane by lane in scalar code, not a
    // gather and a scatter: the next step's gather waited on the last scatter (over half of this
    // pass's samples; gathering ahead of the scatter saved less, docs/DESIGN.md). Lanes past their
    // count add 0, which leaves a sum of b's (never -0) as it was.
    for (int j = 0; j < N; ++j) std::fill(hist + size_t(j) * kTexels + size_t(l0), hist + size_t(j) * kTexels + size_t(l0 + L), 0.0f);
    const VI texel = hn::Add(hn::Iota(di, 0), hn::Set(di, l0));
    HWY_ALIGN int32_t at[HWY_MAX_BYTES / 4];
    HWY_ALIGN float add[HWY_MAX_BYTES / 4];
    for (uint32_t j = 0; j < s.most; ++j) {
      const Step f = step_at(runs, s, j);
      hn::Store(hn::Add(texel, hn::Mul(unit_bin(N, f.d), hn::Set(di, kTexels))), di, at);
      hn::Store(hn::IfThenElseZero(f.active, f.b), df, add);
      for (int i = 0; i < L; ++i) hist[at[i]] += add[i];
    }
  }
}

// texel::quantile_centres per lane, the slices walked once for the lanes together (neighbouring
// texels cover similar slices; in slot order the walk covered as many slices, docs/DESIGN.md): at slice j each lane places its next centres while their
// quantile lies within the weight up to j (every one left at its last slice), with the scalar
// kernel's operations on its own texel in its order. Lanes whose texel has fragments but no
// weight take the uniform cells, in scalar code.
// KC: K as a constant (dc-plus's default 8), else 0 and K = K_of.
template <int KC>
void QuantileCentresK(const float* z_min_of, const float* z_max_of, int N, const float* hist, int K_of, float* clusters,
                      uint8_t* n_of) {
  const int K = KC ? KC : K_of;
  const DF df;
  const DI di;
  const int L = int(hn::Lanes(df));
  const int stride = 3 * K;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f), half = hn::Set(df, 0.5f), K_f = hn::Set(df, float(K));
  const VI K_i = hn::Set(di, K);
  // The quantile (k + 1/2) / K of every k in lane k, the same operations as per lane below, so that
  // a lane's next target is a lookup and a product, not a division at every slice (where a vector
  // holds K lanes; the lanes past K are never placed, so their index is clamped).
  const bool lookup = L >= K;
  const VF quantile = hn::Div(hn::Add(hn::ConvertTo(df, hn::Iota(di, 0)), half), K_f);
  const VI last_k = hn::Set(di, K - 1);
  float edge[texel::kDcPlusMaxSlices + 1];  // float(j) / float(N), once a tile instead of twice a slice and vector
  for (int j = 0; j <= N; ++j) edge[j] = float(j) / float(N);
  const auto target_of = [&](VI next, VF total) {
    if (lookup) return hn::Mul(hn::TableLookupLanes(quantile, hn::IndicesFromVec(df, hn::Min(next, last_k))), total);
    return hn::Mul(hn::Div(hn::Add(hn::ConvertTo(df, next), half), K_f), total);
  };
  for (int l0 = 0; l0 < kTexels; l0 += L) {
    const VF z_min = hn::LoadU(df, z_min_of + l0), z_max = hn::LoadU(df, z_max_of + l0);
    const MF has = hn::Ge(z_max, z_min);  // fragments: no fragment leaves z_min > z_max
    // The vector's texels are contiguous: their spreads, weights (and an empty texel's centres) 0.
    std::fill(clusters + size_t(l0) * size_t(stride), clusters + size_t(l0 + L) * size_t(stride), 0.0f);
    if (hn::AllFalse(df, has)) {
      std::fill(n_of + l0, n_of + l0 + L, uint8_t(0));
      continue;
    }
    VF c[kMaxK];
    HS_UNROLL_K
    for (int k = 0; k < kMaxK; ++k) c[k] = zero;
    HWY_ALIGN int32_t first[HWY_MAX_BYTES / 4], last[HWY_MAX_BYTES / 4], any[HWY_MAX_BYTES / 4];
    const VI j0 = unit_bin(N, z_min), j1 = unit_bin(N, z_max);
    hn::Store(j0, di, first);
    hn::Store(j1, di, last);
    hn::Store(hn::IfThenElseZero(hn::RebindMask(di, has), hn::Set(di, 1)), di, any);
    int j_lo = N, j_hi = -1;
    for (int i = 0; i < L; ++i)
      if (any[i]) j_lo = std::min(j_lo, first[i]), j_hi = std::max(j_hi, last[i]);
    VF total = zero;
    for (int j = j_lo; j <= j_hi; ++j) {
      const VI jv = hn::Set(di, j);
      const MF in = hn::And(has, hn::RebindMask(df, hn::Not(hn::Or(hn::Lt(jv, j0), hn::Lt(j1, jv)))));
      total = hn::IfThenElse(in, hn::Add(total, hn::LoadU(df, hist + size_t(j) * kTexels + size_t(l0))), total);
    }
    const MF quantiles = hn::And(has, hn::Gt(total, zero));
    VI next = hn::Zero(di);  // the next centre of each lane
    VF before = zero;        // weight of the slices before j
    for (int j = j_lo; j <= j_hi; ++j) {
      const VI jv = hn::Set(di, j);
      const MF in = hn::And(quantiles, hn::RebindMask(df, hn::Not(hn::Or(hn::Lt(jv, j0), hn::Lt(j1, jv)))));
      if (hn::AllFalse(df, in)) continue;
      const VF h = hn::LoadU(df, hist + size_t(j) * kTexels + size_t(l0));
      const VF after = hn::Add(before, h);
      const MF at_last = hn::RebindMask(df, hn::Eq(jv, j1));
      // The slice's bounds: max(j / N, z_min), min((j + 1) / N, z_max), hi = max(hi, lo).
      const VF a = hn::Set(df, edge[j]), b = hn::Set(df, edge[j + 1]);
      const VF lo = hn::IfThenElse(hn::Lt(a, z_min), z_min, a);
      VF hi = hn::IfThenElse(hn::Lt(z_max, b), z_max, b);
      hi = hn::IfThenElse(hn::Lt(hi, lo), lo, hi);
      const MF has_h = hn::Gt(h, zero);
      for (int step = 0; step < K; ++step) {
        const VF target = target_of(next, total);
        const MF place = hn::And(hn::And(in, hn::RebindMask(df, hn::Lt(next, K_i))),
                                 hn::Or(hn::Le(target, after), at_last));
        if (hn::AllFalse(df, place)) break;
        VF f = hn::IfThenElse(has_h, hn::Div(hn::Sub(target, before), h), half);
        f = hn::IfThenElse(hn::Lt(f, zero), zero, hn::IfThenElse(hn::Gt(f, one), one, f));
        const VF centre = hn::Add(lo, hn::Mul(f, hn::Sub(hi, lo)));
        HS_UNROLL_K
        for (int k = 0; k < kMaxK; ++k) {
          if (k >= K) break;
          c[k] = hn::IfThenElse(hn::And(place, hn::RebindMask(df, hn::Eq(next, hn::Set(di, k)))), centre, c[k]);
        }
        next = hn::Add(next, hn::IfThenElseZero(hn::RebindMask(di, place), hn::Set(di, 1)));
      }
      before = hn::IfThenElse(in, after, before);
    }
    HS_UNROLL_K
    for (int k = 0; k < kMaxK; ++k) {
      if (k >= K) break;
      store_strided(c[k], clusters, l0, stride, k);
    }
    HWY_ALIGN int32_t placed[HWY_MAX_BYTES / 4];
    hn::Store(hn::IfThenElseZero(hn::RebindMask(di, quantiles), hn::Set(di, 1)), di, placed);
    for (int i = 0; i < L; ++i) {
      const size_t l = size_t(l0 + i);
      n_of[l] = uint8_t(any[i] ? K : 0);
      if (any[i] && !placed[i])
        for (int k = 0; k < K; ++k) clusters[l * size_t(stride) + size_t(k)] = texel::initial_centre(k, K, z_min_of[l], z_max_of[l], 1.0f);
    }
  }
}

void QuantileCentres(const float* z_min, const float* z_max, int N, const float* hist, int K, float* clusters,
                     uint8_t* n) {
  if (K == kMaxK) return QuantileCentresK<kMaxK>(z_min, z_max, N, hist, K, clusters, n);
  return QuantileCentresK<0>(z_min, z_max, N, hist, K, clusters, n);
}

// Per-texel words: element w of each lane's texel (stride words a texel), as the scalar stores.
// texel_of: lane l0 + i is texel texel_of[l0 + i] (nullptr: l0 + i).
HWY_INLINE size_t texel_at(const uint8_t* texel_of, size_t slot) { return texel_of ? size_t(texel_of[slot]) : slot; }
HWY_INLINE void store_words(VI v, uint32_t* base, int l0, int stride, int w, const uint8_t* texel_of) {
  const DI di;
  HWY_ALIGN int32_t lane[HWY_MAX_BYTES / 4];
  hn::Store(v, di, lane);
  for (size_t i = 0; i < hn::Lanes(di); ++i)
    base[texel_at(texel_of, size_t(l0) + i) * size_t(stride) + size_t(w)] = uint32_t(lane[i]);
}

// texel::unorm16 per lane: uint(clamp(x, 0, 1) * 65535 + 0.5), the clamp as the scalar's choices.
HWY_INLINE VI unorm16(VF x) {
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const VF clamped = hn::IfThenElse(hn::Lt(x, zero), zero, hn::IfThenElse(hn::Gt(x, one), one, x));
  return hn::ConvertTo(di, hn::Add(hn::Mul(clamped, hn::Set(df, 65535.0f)), hn::Set(df, 0.5f)));
}

// texel::half_bits per lane, the same integer steps as choices (every value fits int32, so signed
// compares serve).
HWY_INLINE VI half_bits(VF x) {
  const DI di;
  const auto C = [&](int32_t v) { return hn::Set(di, v); };
  const VI f = hn::BitCast(di, x);
  const VI sign = hn::And(hn::ShiftRight<16>(f), C(0x8000));  // arithmetic shift: bit 15 is the sign either way
  const VI a = hn::And(f, C(0x7fffffff));
  // Normal halves: exponent rebiased, 10 mantissa bits, to nearest even (a carry may raise the exponent).
  const VI h = hn::ShiftRight<13>(hn::Sub(a, C(0x38000000)));
  const VI rem = hn::And(a, C(0x1fff));
  const auto up = hn::Or(hn::Gt(rem, C(0x1000)), hn::And(hn::Eq(rem, C(0x1000)), hn::Eq(hn::And(h, C(1)), C(1))));
  VI out = hn::Add(h, hn::IfThenElseZero(up, C(1)));
  // Subnormal halves in units of 2^-24 (shift kept in [1, 31] for the lanes that are not).
  const VI e = hn::ShiftRight<23>(a), m = hn::Or(hn::And(a, C(0x7fffff)), C(0x800000));
  const VI shift = hn::Min(hn::Max(hn::Sub(C(126), e), C(1)), C(31));
  const VI half = C(1) << hn::Sub(shift, C(1));
  const VI sub_rem = hn::And(m, hn::Sub(C(1) << shift, C(1)));
  const VI q = m >> shift;
  const auto sub_up = hn::Or(hn::Gt(sub_rem, half), hn::And(hn::Eq(sub_rem, half), hn::Eq(hn::And(q, C(1)), C(1))));
  const VI sub = hn::IfThenElseZero(hn::Gt(a, C(0x33000000)), hn::Add(q, hn::IfThenElseZero(sub_up, C(1))));
  out = hn::IfThenElse(hn::Lt(a, C(0x38800000)), sub, out);
  out = hn::IfThenElse(hn::Lt(a, C(0x477ff000)), out, C(0x7c00));  // from 65520 up: inf
  const VI nan = hn::Or(C(0x7c00), hn::IfThenElseZero(hn::Gt(a, C(0x7f800000)),
                                                       hn::Or(C(0x200), hn::And(hn::ShiftRight<13>(a), C(0x3ff)))));
  out = hn::IfThenElse(hn::Lt(a, C(0x7f800000)), out, nan);
  return hn::Or(sign, out);
}


// texel::dcplus_pack of q16 texels per lane, every texel of the tile, into words (stride a texel).
void DcPlusPackQ16(const float* z_min_of, const float* z_max_of, const float* clusters, const uint32_t* bits, int K,
                   bool occupancy, uint32_t* words, const uint8_t* texel_of) {
  const DF df;
  const DI di;
  const int L = int(hn::Lanes(df));
  const int cstride = 3 * K, c = HS_DCPLUS_CLUSTERS_AT;
  const uint32_t format = HS_DCPLUS_Q16 | (occupancy ? HS_DCPLUS_OCCUPANCY : 0u);
  const int stride = HS_DCPLUS_STRIDE(K, format), bits_at = HS_DCPLUS_BITS_AT(K, format);
  const VF zero = hn::Zero(df);
#if HWY_TARGET <= HWY_AVX3
  if (K == kMaxK && stride == 16) {  // with bits (the default): a texel is a vector, 16 texels a transpose
    const hn::RebindToUnsigned<DI> du;
    for (int l0 = 0; l0 < kTexels; l0 += L) {
      // The 16 texels' 24 floats (mu, sigma, W) as one vector each: floats 0..15 and 8..23 of
      // every texel, transposed.
      VF rows[16], col[3 * kMaxK], high[16];
      for (int r = 0; r < 16; ++r) rows[r] = hn::LoadU(df, clusters + size_t(l0 + r) * size_t(cstride));
      transpose16(rows, col);
      for (int r = 0; r < 16; ++r) rows[r] = hn::LoadU(df, clusters + size_t(l0 + r) * size_t(cstride) + 8);
      transpose16(rows, high);
      for (int j = 16; j < 3 * kMaxK; ++j) col[j] = high[j - 8];
      VI w[16];
      const VF z_min = hn::LoadU(df, z_min_of + l0), z_max = hn::LoadU(df, z_max_of + l0);
      w[HS_DCPLUS_Z_MIN_AT] = hn::BitCast(di, z_min);
      w[HS_DCPLUS_Z_MAX_AT] = hn::BitCast(di, z_max);
      const VF range = hn::Sub(z_max, z_min);
      const VF inv = hn::IfThenElseZero(hn::Gt(range, zero), hn::Div(hn::Set(df, 1.0f), range));
      HS_UNROLL_K
      for (int k = 0; k < kMaxK; ++k) {
        if (k >= K) break;
        const VF m = hn::Mul(hn::Sub(col[k], z_min), inv);
        const VF sd = hn::Mul(col[K + k], inv);
        w[c + k] = hn::Or(unorm16(m), hn::ShiftLeft<16>(unorm16(sd)));
      }
      HS_UNROLL_K
      for (int i = 0; i < kMaxK / 2; ++i) {
        if (i >= (K + 1) / 2) break;
        const VF a = col[2 * K + 2 * i];
        const VF b = 2 * i + 1 < K ? col[2 * K + 2 * i + 1] : zero;
        w[c + K + i] = hn::Or(half_bits(a), hn::ShiftLeft<16>(half_bits(b)));
      }
      // bits[2 l] and bits[2 l + 1] of the 16 texels: the even and odd words of 32.
      const auto lo = hn::LoadU(du, bits + 2 * size_t(l0)), hi = hn::LoadU(du, bits + 2 * size_t(l0) + 16);
      w[bits_at] = hn::BitCast(di, hn::ConcatEven(du, hi, lo));
      w[bits_at + 1] = hn::BitCast(di, hn::ConcatOdd(du, hi, lo));
      VI texel[16];
      transpose16(w, texel);
      for (int i = 0; i < 16; ++i)
        hn::StoreU(texel[i], di, reinterpret_cast<int32_t*>(words) + texel_at(texel_of, size_t(l0 + i)) * 16);
    }
    return;
  }
#endif
  for (int l0 = 0; l0 < kTexels; l0 += L) {
    const VF z_min = hn::LoadU(df, z_min_of + l0), z_max = hn::LoadU(df, z_max_of + l0);
    store_words(hn::BitCast(di, z_min), words, l0, stride, HS_DCPLUS_Z_MIN_AT, texel_of);
    store_words(hn::BitCast(di, z_max), words, l0, stride, HS_DCPLUS_Z_MAX_AT, texel_of);
    const VF range = hn::Sub(z_max, z_min);
    const VF inv = hn::IfThenElseZero(hn::Gt(range, zero), hn::Div(hn::Set(df, 1.0f), range));
    for (int k = 0; k < K; ++k) {
      const VF m = hn::Mul(hn::Sub(load_strided(clusters, l0, cstride, k), z_min), inv);
      const VF s = hn::Mul(load_strided(clusters, l0, cstride, K + k), inv);
      store_words(hn::Or(unorm16(m), hn::ShiftLeft<16>(unorm16(s))), words, l0, stride, c + k, texel_of);
    }
    for (int i = 0; i < (K + 1) / 2; ++i) {
      const VF a = load_strided(clusters, l0, cstride, 2 * K + 2 * i);
      const VF b = 2 * i + 1 < K ? load_strided(clusters, l0, cstride, 2 * K + 2 * i + 1) : zero;
      store_words(hn::Or(half_bits(a), hn::ShiftLeft<16>(half_bits(b))), words, l0, stride, c + K + i, texel_of);
    }
    if (occupancy)
      for (int i = 0; i < L; ++i) {
        const size_t l = size_t(l0 + i), texel = texel_at(texel_of, l);
        words[texel * size_t(stride) + size_t(bits_at)] = bits[2 * l];
        words[texel * size_t(stride) + size_t(bits_at) + 1] = bits[2 * l + 1];
      }
  }
}

template <ClusterSums kWhat>
void NearestSumsOf(const TexelRuns& runs, int K, const float* centres, int centre_stride, const uint8_t* n, float* sums) {
  if (K == 4) return NearestSumsK<4, true, kWhat>(runs, K, centres, centre_stride, n, sums);
  if (K == kMaxK) return NearestSumsK<kMaxK, true, kWhat>(runs, K, centres, centre_stride, n, sums);
  return NearestSumsK<kMaxK, false, kWhat>(runs, K, centres, centre_stride, n, sums);
}

void NearestSums(const TexelRuns& runs, ClusterSums what, int K, const float* centres, int centre_stride, const uint8_t* n,
                 float* sums) {
  // K as a constant where it is dc's default (4) or dc-plus's (8), so the cluster loops unroll into registers.
  switch (what) {
    case ClusterSums::Means:
      return NearestSumsOf<ClusterSums::Means>(runs, K, centres, centre_stride, n, sums);
    case ClusterSums::Moments:
      return NearestSumsOf<ClusterSums::Moments>(runs, K, centres, centre_stride, n, sums);
    case ClusterSums::Spread:
      return NearestSumsOf<ClusterSums::Spread>(runs, K, centres, centre_stride, n, sums);
    case ClusterSums::Offsets:
      return NearestSumsOf<ClusterSums::Offsets>(runs, K, centres, centre_stride, n, sums);
  }
}

void UniformHistogram(const TexelRuns& runs, int N, const float* z_min, const float* z_max, float* B) {
  const DF df;
  const DI di;
  const int L = int(hn::Lanes(df));
  for (int l0 = 0; l0 < kTexels; l0 += L) {
    const Lanes s = lanes_at(runs, l0);
    if (s.most == 0) continue;
    std::fill(B + size_t(l0) * size_t(N), B + size_t(l0 + L) * size_t(N), 0.0f);
    const VF lo = hn::LoadU(df, z_min + l0), hi = hn::LoadU(df, z_max + l0);
    const VI bin0 = hn::Mul(hn::Add(hn::Iota(di, 0), hn::Set(di, l0)), hn::Set(di, N));
    for (uint32_t j = 0; j < s.most; ++j) {
      const Step f = step_at(runs, s, j);
      // Each lane adds to its own texel's bins: no two lanes meet.
      const VI at = hn::Add(bin0, uniform_bin(lo, hi, N, f.d));
      const VF h = hn::GatherIndex(df, B, at);
      hn::ScatterIndex(hn::IfThenElse(f.active, hn::Add(h, f.b), h), df, B, at);
    }
  }
}

template <int KM>
void HistogramK(const TexelRuns& runs, int K, const float* bounds, const float* mu_of, const uint8_t* n_of, float* B) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    VF H[KM], L[KM], R[KM], mu[KM];
    for (int k = 0; k < KM; ++k) H[k] = L[k] = R[k] = mu[k] = hn::Zero(df);
    if (s.most > 0) {
      const VI n = clusters_at(n_of, l0, K);
      for (int k = 0; k < K; ++k) {
        L[k] = load_strided(bounds, l0, 2 * K, k);
        R[k] = load_strided(bounds, l0, 2 * K, K + k);
        mu[k] = load_strided(mu_of, l0, K, k);
      }
      for (uint32_t j = 0; j < s.most; ++j) {
        const Step f = step_at(runs, s, j);
        // The first bin k < n with L_k <= d <= R_k, else the nearest mean's (looked for only when
        // a lane needs it: most fragments lie in a bin).
        VI bin = hn::Zero(di);
        MF found = hn::Lt(hn::Zero(df), hn::Zero(df));
        for (int k = 0; k < KM; ++k) {
          if (k >= K) break;
          const MF in = hn::AndNot(found, hn::And(hn::And(hn::Ge(f.d, L[k]), hn::Le(f.d, R[k])),
                                                  hn::RebindMask(df, hn::Lt(hn::Set(di, k), n))));
          bin = hn::IfThenElse(hn::RebindMask(di, in), hn::Set(di, k), bin);
          found = hn::Or(found, in);
        }
        if (!hn::AllFalse(df, hn::AndNot(found, f.active)))
          bin = hn::IfThenElse(hn::RebindMask(di, found), bin, nearest<KM>(mu, K, n, f.d));
        for (int k = 0; k < KM; ++k) {
          if (k >= K) break;
          const MF hit = lane_is(bin, k, f.active);
          H[k] = hn::IfThenElse(hit, hn::Add(H[k], f.b), H[k]);
        }
      }
    }
    if (s.most == 0) continue;  // no texel of the vector has fragments: the callers skip them
    for (int k = 0; k < K; ++k) store_strided(H[k], B, l0, K, k);
  }
}

void Histogram(const TexelRuns& runs, int K, const float* bounds, const float* mu, const uint8_t* n, float* B) {
  return K == 4 ? HistogramK<4>(runs, K, bounds, mu, n, B) : HistogramK<kMaxK>(runs, K, bounds, mu, n, B);
}

// ---- dc and dc-fused, K = KM exactly (cpu/tile_sweeps.h: dc_means ... dc_histogram) ----------

// The sums of one vector of texels about the centres c (NaN past each lane's n: never nearest),
// in fragment order: W, and A = sum b d (Means), sum b r (Moments, Q = sum b r r) or sum b r r
// (Spread), r = d - the nearest centre, the macros' products.
template <int KM, ClusterSums kWhat>
HWY_INLINE void ClusterSweep(const TexelRuns& runs, const Lanes& s, const VF* c, VF* W, VF* A, VF* Q) {
  const DF df;
  for (int k = 0; k < KM; ++k) W[k] = A[k] = Q[k] = hn::Zero(df);
  for (uint32_t j = 0; j < s.most; ++j) {
    add_to_nearest<KM, kWhat>(c, KM, step_at(runs, s, j), W, A, Q);
  }
}

// texel::initial_centre(k, KM, z_min, z_max, init_scale) per lane: the scalar's
// z_min + ((init_scale * (k + 0.5)) / K) * (z_max - z_min), its first factor the same float.
template <int KM>
HWY_INLINE void InitialCentres(VF z_min, VF z_max, float init_scale, VF* c) {
  const DF df;
  const VF range = hn::Sub(z_max, z_min);
  for (int k = 0; k < KM; ++k) {
    const float f = init_scale * (float(k) + 0.5f) / float(KM);
    c[k] = hn::Add(z_min, hn::Mul(hn::Set(df, f), range));
  }
}

// Where `value` goes in the compaction of the clusters that pass `valid`, slot m of the lanes:
// out[s] = value where valid and m = s (s <= k, the slots cluster k can reach).
template <int KM>
HWY_INLINE void CompactInto(VF* out, int k, MF valid, VI m, VF value) {
  const DF df;
  const DI di;
  for (int s = 0; s <= k; ++s) {
    const MF at = hn::And(valid, hn::RebindMask(df, hn::Eq(m, hn::Set(di, s))));
    out[s] = hn::IfThenElse(at, value, out[s]);
  }
}

// The centres of the lanes' n clusters from k-major mu, NaN past n (c[0] always the stored one).
template <int KM>
HWY_INLINE void LoadCentres(const float* mu, VI n, int l0, VF* c) {
  const DF df;
  const DI di;
  const VF nan = hn::BitCast(df, hn::Set(di, 0x7fc00000));
  c[0] = hn::LoadU(df, mu + l0);
  for (int k = 1; k < KM; ++k)
    c[k] = hn::IfThenElse(hn::RebindMask(df, hn::Lt(hn::Set(di, k), n)), hn::LoadU(df, mu + size_t(k) * kTexels + l0), nan);
}

// texel::cluster_bins per lane, sigma given: L, R for k < n (the others unspecified).
template <int KM>
HWY_INLINE void ClusterBins(const VF* mu, const VF* sigma, VI n, VF z_min, VF z_max, VF* L, VF* R) {
  const DF df;
  const DI di;
  const VF g = hn::Set(df, texel::kSqrt3), half = hn::Set(df, 0.5f);
  for (int k = 0; k < KM; ++k) {
    L[k] = hn::Sub(mu[k], hn::Mul(g, sigma[k]));
    R[k] = hn::Add(mu[k], hn::Mul(g, sigma[k]));
  }
  // The overlap rule in the scalar's order: step k moves R[k] and L[k + 1], which step k + 1 reads.
  for (int k = 0; k + 1 < KM; ++k) {
    const MF overlap = hn::And(hn::RebindMask(df, hn::Lt(hn::Set(di, k + 1), n)), hn::Gt(R[k], L[k + 1]));
    VF m = hn::Mul(half, hn::Add(R[k], L[k + 1]));
    m = hn::IfThenElse(hn::Lt(m, mu[k]), mu[k], hn::IfThenElse(hn::Gt(m, mu[k + 1]), mu[k + 1], m));
    R[k] = hn::IfThenElse(overlap, m, R[k]);
    L[k + 1] = hn::IfThenElse(overlap, m, L[k + 1]);
  }
  for (int k = 0; k < KM; ++k) {
    L[k] = hn::IfThenElse(hn::Lt(L[k], z_min), z_min, hn::IfThenElse(hn::Gt(L[k], z_max), z_max, L[k]));
    R[k] = hn::IfThenElse(hn::Lt(R[k], L[k]), L[k], hn::IfThenElse(hn::Gt(R[k], z_max), z_max, R[k]));
  }
}

template <int KM>
void DcMeansK(const TexelRuns& runs, float init_scale, const float* z_min_of, const float* z_max_of, float* mu_of,
              int32_t* n_of) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  const VF zero = hn::Zero(df);
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    if (s.most == 0) {
      hn::StoreU(hn::Zero(di), di, n_of + l0);
      continue;
    }
    const VF z_min = hn::LoadU(df, z_min_of + l0), z_max = hn::LoadU(df, z_max_of + l0);
    VF c[KM], W[KM], M[KM], Q[KM];
    InitialCentres<KM>(z_min, z_max, init_scale, c);
    ClusterSweep<KM, ClusterSums::Means>(runs, s, c, W, M, Q);
    // texel::cluster_means: mu[n++] = M / W for W > 0; none for a texel without fragments.
    VF mu[KM];
    VI m = hn::Zero(di);
    for (int k = 0; k < KM; ++k) mu[k] = zero;
    for (int k = 0; k < KM; ++k) {
      const MF valid = hn::Gt(W[k], zero);
      CompactInto<KM>(mu, k, valid, m, hn::Div(M[k], W[k]));
      m = hn::Add(m, hn::IfThenElseZero(hn::RebindMask(di, valid), hn::Set(di, 1)));
    }
    const MF has = hn::Ge(z_max, z_min);
    hn::StoreU(hn::IfThenElseZero(hn::RebindMask(di, has), m), di, n_of + l0);
    for (int k = 0; k < KM; ++k) hn::StoreU(mu[k], df, mu_of + size_t(k) * kTexels + l0);
  }
}

template <int KM>
void DcSpreadBinsK(const TexelRuns& runs, const float* z_min_of, const float* z_max_of, const float* mu_of,
                   const int32_t* n_of, float* L_of, float* R_of) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  const VF zero = hn::Zero(df);
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const VI n = hn::LoadU(di, n_of + l0);
    if (hn::AllTrue(di, hn::Eq(n, hn::Zero(di)))) continue;  // no clusters: the callers skip them
    const Lanes s = lanes_at(runs, l0);
    VF c[KM], W[KM], S[KM], Q[KM];
    LoadCentres<KM>(mu_of, n, l0, c);
    ClusterSweep<KM, ClusterSums::Spread>(runs, s, c, W, S, Q);
    // texel::cluster_spreads: sqrt(S / W) where W > 0, else 0.
    VF sigma[KM], L[KM], R[KM];
    for (int k = 0; k < KM; ++k) sigma[k] = hn::IfThenElse(hn::Gt(W[k], zero), hn::Sqrt(hn::Div(S[k], W[k])), zero);
    ClusterBins<KM>(c, sigma, n, hn::LoadU(df, z_min_of + l0), hn::LoadU(df, z_max_of + l0), L, R);
    for (int k = 0; k < KM; ++k) {
      hn::StoreU(L[k], df, L_of + size_t(k) * kTexels + l0);
      hn::StoreU(R[k], df, R_of + size_t(k) * kTexels + l0);
    }
  }
}

template <int KM>
void DcFusedBinsK(const TexelRuns& runs, float init_scale, const float* z_min_of, const float* z_max_of, float* mu_of,
                  int32_t* n_of, float* L_of, float* R_of) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  const VF zero = hn::Zero(df);
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    if (s.most == 0) {
      hn::StoreU(hn::Zero(di), di, n_of + l0);
      continue;
    }
    const VF z_min = hn::LoadU(df, z_min_of + l0), z_max = hn::LoadU(df, z_max_of + l0);
    VF c[KM], W[KM], M[KM], Q[KM];
    InitialCentres<KM>(z_min, z_max, init_scale, c);
    ClusterSweep<KM, ClusterSums::Moments>(runs, s, c, W, M, Q);
    // texel::clusters_from_moments: the clusters with W > 0, compacted.
    VF mu[KM], sigma[KM], L[KM], R[KM];
    VI m = hn::Zero(di);
    for (int k = 0; k < KM; ++k) mu[k] = sigma[k] = zero;
    for (int k = 0; k < KM; ++k) {
      const MF valid = hn::Gt(W[k], zero);
      const VF mean_offset = hn::Div(M[k], W[k]);
      const VF variance = hn::Sub(hn::Div(Q[k], W[k]), hn::Mul(mean_offset, mean_offset));
      CompactInto<KM>(mu, k, valid, m, hn::Add(c[k], mean_offset));
      CompactInto<KM>(sigma, k, valid, m, hn::Sqrt(hn::IfThenElse(hn::Lt(zero, variance), variance, zero)));
      m = hn::Add(m, hn::IfThenElseZero(hn::RebindMask(di, valid), hn::Set(di, 1)));
    }
    const VI n = hn::IfThenElseZero(hn::RebindMask(di, hn::Ge(z_max, z_min)), m);
    ClusterBins<KM>(mu, sigma, n, z_min, z_max, L, R);
    hn::StoreU(n, di, n_of + l0);
    for (int k = 0; k < KM; ++k) {
      hn::StoreU(mu[k], df, mu_of + size_t(k) * kTexels + l0);
      hn::StoreU(L[k], df, L_of + size_t(k) * kTexels + l0);
      hn::StoreU(R[k], df, R_of + size_t(k) * kTexels + l0);
    }
  }
}

template <int KM>
void DcHistogramK(const TexelRuns& runs, const float* L_of, const float* R_of, const float* mu_of, const int32_t* n_of,
                  float* B_of) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  const VF nan = hn::BitCast(df, hn::Set(di, 0x7fc00000));
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const VI n = hn::LoadU(di, n_of + l0);
    if (hn::AllTrue(di, hn::Eq(n, hn::Zero(di)))) continue;  // no clusters: the callers skip them
    const Lanes s = lanes_at(runs, l0);
    // Bins past a lane's n start at NaN, so that no depth lies in them; means too (nearest_hits).
    VF L[KM], R[KM], mu[KM], H[KM];
    LoadCentres<KM>(mu_of, n, l0, mu);
    for (int k = 0; k < KM; ++k) {
      const MF in = hn::RebindMask(df, hn::Lt(hn::Set(di, k), n));
      L[k] = hn::IfThenElse(in, hn::LoadU(df, L_of + size_t(k) * kTexels + l0), nan);
      R[k] = hn::LoadU(df, R_of + size_t(k) * kTexels + l0);
      H[k] = hn::Zero(df);
    }
    for (uint32_t j = 0; j < s.most; ++j) {
      const Step f = step_at(runs, s, j);
      // texel::histogram_bin: the first bin holding d (hit[k]: in bin k and in none before; the
      // inactive lanes count as placed), else the nearest mean's, looked for only when a lane
      // needs it (most fragments lie in a bin).
      MF placed = hn::Not(f.active), hit[KM];
      for (int k = 0; k < KM; ++k) {
        const MF in = hn::And(hn::Ge(f.d, L[k]), hn::Le(f.d, R[k]));
        hit[k] = hn::AndNot(placed, in);
        placed = hn::Or(placed, in);
      }
      if (!hn::AllTrue(df, placed)) {
        VF centre;
        MF nearest[KM];
        nearest_hits<KM>(mu, KM, f.d, hn::Not(placed), nearest, &centre);
        for (int k = 0; k < KM; ++k) hit[k] = hn::Or(hit[k], nearest[k]);
      }
      for (int k = 0; k < KM; ++k) H[k] = hn::IfThenElse(hit[k], hn::Add(H[k], f.b), H[k]);
    }
    for (int k = 0; k < KM; ++k) hn::StoreU(H[k], df, B_of + size_t(k) * kTexels + l0);
  }
}

void DcMeans(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
             int32_t* n) {
  return K == 4 ? DcMeansK<4>(runs, init_scale, z_min, z_max, mu, n) : DcMeansK<kMaxK>(runs, init_scale, z_min, z_max, mu, n);
}
void DcSpreadBins(const TexelRuns& runs, int K, const float* z_min, const float* z_max, const float* mu,
                  const int32_t* n, float* L, float* R) {
  return K == 4 ? DcSpreadBinsK<4>(runs, z_min, z_max, mu, n, L, R) : DcSpreadBinsK<kMaxK>(runs, z_min, z_max, mu, n, L, R);
}
void DcFusedBins(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
                 int32_t* n, float* L, float* R) {
  return K == 4 ? DcFusedBinsK<4>(runs, init_scale, z_min, z_max, mu, n, L, R)
                : DcFusedBinsK<kMaxK>(runs, init_scale, z_min, z_max, mu, n, L, R);
}
void DcHistogram(const TexelRuns& runs, int K, const float* L, const float* R, const float* mu, const int32_t* n,
                 float* B) {
  return K == 4 ? DcHistogramK<4>(runs, L, R, mu, n, B) : DcHistogramK<kMaxK>(runs, L, R, mu, n, B);
}

template <int KM>
void DomLayersK(const TexelRuns& runs, int K, const float* z0_of, const float* layer_end, float* B) {
  const DF df;
  const DI di;
  const int N = int(hn::Lanes(df));
  VF end[KM];
  for (int k = 0; k < KM; ++k) end[k] = hn::Set(df, k < K ? layer_end[k] : 0.0f);
  for (int l0 = 0; l0 < kTexels; l0 += N) {
    const Lanes s = lanes_at(runs, l0);
    VF H[KM];
    for (int k = 0; k < KM; ++k) H[k] = hn::Zero(df);
    if (s.most > 0) {
      const VF z0 = hn::LoadU(df, z0_of + l0);
      for (uint32_t j = 0; j < s.most; ++j) {
        const Step f = step_at(runs, s, j);
        // texel::dom_layer: the first k < K - 1 with d - z0 <= end[k], else K - 1.
        const VF rel = hn::Sub(f.d, z0);
        VI layer = hn::Set(di, K - 1);
        MF found = hn::Lt(hn::Zero(df), hn::Zero(df));
        for (int k = 0; k < KM - 1; ++k) {
          if (k >= K - 1) break;
          const MF in = hn::AndNot(found, hn::Le(rel, end[k]));
          layer = hn::IfThenElse(hn::RebindMask(di, in), hn::Set(di, k), layer);
          found = hn::Or(found, in);
        }
        for (int k = 0; k < KM; ++k) {
          if (k >= K) break;
          const MF hit = lane_is(layer, k, f.active);
          H[k] = hn::IfThenElse(hit, hn::Add(H[k], f.b), H[k]);
        }
      }
    }
    if (s.most == 0) continue;  // no texel of the vector has fragments: the callers skip them
    for (int k = 0; k < K; ++k) store_strided(H[k], B, l0, K, k);
  }
}

void DomLayers(const TexelRuns& runs, int K, const float* z0, const float* layer_end, float* B) {
  return K == 4 ? DomLayersK<4>(runs, K, z0, layer_end, B) : DomLayersK<kMaxK>(runs, K, z0, layer_end, B);
}

int VectorLanes() { return int(hn::Lanes(DF())); }

}  // namespace HWY_NAMESPACE
}  // namespace hs::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace hs::cpu {

HWY_EXPORT(DepthRange);
HWY_EXPORT(NearestSums);
HWY_EXPORT(Histogram);
HWY_EXPORT(RangeAndSlices);
HWY_EXPORT(QuantileCentres);
HWY_EXPORT(LloydStep);
HWY_EXPORT(DcPlusPackQ16);
HWY_EXPORT(DomLayers);
HWY_EXPORT(DcMeans);
HWY_EXPORT(DcSpreadBins);
HWY_EXPORT(DcFusedBins);
HWY_EXPORT(DcHistogram);
HWY_EXPORT(VectorLanes);
HWY_EXPORT(UniformHistogram);

namespace sweeps {
namespace {
std::atomic<bool>& enabled_flag() {
  static std::atomic<bool> flag{[] {
    const char* v = std::getenv("HS_SWEEPS");
    if (v && std::strcmp(v, "scalar") == 0) return false;
    // Highway's portable target evaluates one lane at a time and both sides of every choice.
    const int64_t best = hwy::SupportedTargets() & HWY_TARGETS & -(hwy::SupportedTargets() & HWY_TARGETS);
    return best != HWY_SCALAR && best != HWY_EMU128;
  }()};
  return flag;
}
}  // namespace

bool enabled() { return enabled_flag().load(std::memory_order_relaxed); }
void set_enabled(bool on) { enabled_flag().store(on, std::memory_order_relaxed); }
int lanes() { return HWY_DYNAMIC_DISPATCH(VectorLanes)(); }

void depth_range(const TexelRuns& runs, float* z_min, float* z_max) {
  HWY_DYNAMIC_DISPATCH(DepthRange)(runs, z_min, z_max);
}
void nearest_sums(const TexelRuns& runs, ClusterSums what, int K, const float* centres, int centre_stride,
                  const uint8_t* n, float* sums) {
  HWY_DYNAMIC_DISPATCH(NearestSums)(runs, what, K, centres, centre_stride, n, sums);
}
void range_and_slices(const TexelRuns& runs, float* z_min, float* z_max, float* b_max, int N, float* hist) {
  HWY_DYNAMIC_DISPATCH(RangeAndSlices)(runs, z_min, z_max, b_max, N, hist);
}
void quantile_centres(const float* z_min, const float* z_max, int N, const float* hist, int K, float* clusters,
                      uint8_t* n) {
  HWY_DYNAMIC_DISPATCH(QuantileCentres)(z_min, z_max, N, hist, K, clusters, n);
}
void lloyd_step(const TexelRuns& runs, int K, float* clusters, uint8_t* n, const float* z_min, const float* z_max,
                const float* threshold, uint32_t* bits, bool front_cells, bool spreads) {
  HWY_DYNAMIC_DISPATCH(LloydStep)(runs, K, clusters, n, z_min, z_max, threshold, bits, front_cells, spreads);
}
void dcplus_pack_q16(const float* z_min, const float* z_max, const float* clusters, const uint32_t* bits, int K,
                     bool occupancy, uint32_t* words, const uint8_t* texel_of) {
  HWY_DYNAMIC_DISPATCH(DcPlusPackQ16)(z_min, z_max, clusters, bits, K, occupancy, words, texel_of);
}
void uniform_histogram(const TexelRuns& runs, int N, const float* z_min, const float* z_max, float* B) {
  HWY_DYNAMIC_DISPATCH(UniformHistogram)(runs, N, z_min, z_max, B);
}
void histogram(const TexelRuns& runs, int K, const float* bounds, const float* mu, const uint8_t* n, float* B) {
  HWY_DYNAMIC_DISPATCH(Histogram)(runs, K, bounds, mu, n, B);
}
void dom_layers(const TexelRuns& runs, int K, const float* z0, const float* layer_end, float* B) {
  HWY_DYNAMIC_DISPATCH(DomLayers)(runs, K, z0, layer_end, B);
}
bool dc_kernels(int K) { return K == 4 || K == 8; }
void dc_means(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
              int32_t* n) {
  HWY_DYNAMIC_DISPATCH(DcMeans)(runs, K, init_scale, z_min, z_max, mu, n);
}
void dc_spread_bins(const TexelRuns& runs, int K, const float* z_min, const float* z_max, const float* mu,
                    const int32_t* n, float* L, float* R) {
  HWY_DYNAMIC_DISPATCH(DcSpreadBins)(runs, K, z_min, z_max, mu, n, L, R);
}
void dc_fused_bins(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
                   int32_t* n, float* L, float* R) {
  HWY_DYNAMIC_DISPATCH(DcFusedBins)(runs, K, init_scale, z_min, z_max, mu, n, L, R);
}
void dc_histogram(const TexelRuns& runs, int K, const float* L, const float* R, const float* mu, const int32_t* n,
                  float* B) {
  HWY_DYNAMIC_DISPATCH(DcHistogram)(runs, K, L, R, mu, n, B);
}

}  // namespace sweeps
}  // namespace hs::cpu
#endif  // HWY_ONCE
