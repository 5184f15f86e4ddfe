// cpu/camera_resolve_simd.h with Highway. A vector holds N consecutive records (16 with AVX-512).
// Every scalar step of the resolve's shading has its lane form here, written as the scalar text
// computes it: glm's vec3 operations component by component (dot as (x*x + y*y) + z*z, normalize as
// v * (1 / sqrt(dot))), GLSL's min and max as their selects, the branches as masks that keep a sum
// unchanged where the scalar code skips it. So a lane's result is the scalar one to the bit wherever
// it does not go through exp or pow (ResolveMath::Libm: everywhere). shade_records loads its records
// two vectors ahead and prefetches their light-map taps; even K gathers its bins as 64-bit pairs
// (docs/DESIGN.md, "The light taps prefetched, their bins gathered as pairs"). dc-plus maps run
// MapLookup's dc-plus kernel a record a lane (dcplus_depth: DESIGN.md, "Vectorized across records").
#include "cpu/camera_resolve_simd.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "camera_shading_shared.h"
#include "shadow/texel_math.h"  // dc_plus_shared.h after its accessors
#include "texel_layout_shared.h"

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/camera_resolve_simd.cpp"
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3
#endif
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/highway.h>
#include <hwy/cache_control.h>
#include <hwy/contrib/math/math-inl.h>

HWY_BEFORE_NAMESPACE();
namespace hs::cpu {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

using DF = hn::ScalableTag<float>;
using DI = hn::RebindToSigned<DF>;
using VF = hn::Vec<DF>;
using VI = hn::Vec<DI>;
using MF = hn::Mask<DF>;
using MI = hn::Mask<DI>;
// The lights whose lookups shade_records decides once per call (more are decided per vector).
constexpr size_t kMaxResolveLights = 16;

struct V3 {
  VF x, y, z;
};

HWY_INLINE V3 sub(const V3& a, const V3& b) { return {hn::Sub(a.x, b.x), hn::Sub(a.y, b.y), hn::Sub(a.z, b.z)}; }
HWY_INLINE V3 add(const V3& a, const V3& b) { return {hn::Add(a.x, b.x), hn::Add(a.y, b.y), hn::Add(a.z, b.z)}; }
HWY_INLINE V3 scale(const V3& a, VF s) { return {hn::Mul(a.x, s), hn::Mul(a.y, s), hn::Mul(a.z, s)}; }
HWY_INLINE V3 set3(const glm::vec3& v) {
  const DF df;
  return {hn::Set(df, v.x), hn::Set(df, v.y), hn::Set(df, v.z)};
}
// glm::dot: the products, then (x + y) + z.
HWY_INLINE VF dot(const V3& a, const V3& b) {
  return hn::Add(hn::Add(hn::Mul(a.x, b.x), hn::Mul(a.y, b.y)), hn::Mul(a.z, b.z));
}
// glm::normalize: v * inversesqrt(dot(v, v)), inversesqrt being 1 / sqrt.
HWY_INLINE V3 normalize(const V3& v) {
  const DF df;
  return scale(v, hn::Div(hn::Set(df, 1.0f), hn::Sqrt(dot(v, v))));
}
// GLSL's max(x, y) = x < y ? y : x and min(x, y) = y < x ? y : x (shaders/shared_lang.h), NaNs included.
HWY_INLINE VF glsl_max(VF x, VF y) { return hn::IfThenElse(hn::Lt(x, y), y, x); }
HWY_INLINE VF glsl_min(VF x, VF y) { return hn::IfThenElse(hn::Lt(y, x), y, x); }

// f(lane value) per lane through memory: the libm calls of ResolveMath::Libm and the lookups of maps
// without a vector form.
template <class F>
HWY_INLINE VF per_lane(VF x, const F& f) {
  const DF df;
  HWY_ALIGN float v[HWY_MAX_BYTES / 4];
  hn::Store(x, df, v);
  for (size_t i = 0; i < hn::Lanes(df); ++i) v[i] = f(i, v[i]);
  return hn::Load(df, v);
}

// exp(-T) of the lookup and pow(sqrt(u), e) of Kajiya-Kay's lobes. Vector: Highway's Exp (1 ulp) and
// exp(0.5 e log(u)) with its Log (4 ulp); pow(0, e) = 0 (e > 0: the lobe exponents are 1 / r^2 or
// more). Their error against libm, through to the image, is measured by Render.SimdResolveIsWithinItsBound.
template <bool kLibm>
HWY_INLINE VF exp_neg(VF T) {
  const DF df;
  if constexpr (kLibm) return per_lane(T, [](size_t, float t) { return std::exp(-t); });
  return hn::Exp(df, hn::Neg(T));
}
template <bool kLibm>
HWY_INLINE VF pow_sqrt(VF u, float e) {
  const DF df;
  if constexpr (kLibm) return per_lane(u, [e](size_t, float x) { return std::pow(std::sqrt(x), e); });
  const VF positive = hn::IfThenElse(hn::Gt(u, hn::Zero(df)), u, hn::Set(df, 1.0f));  // Log's domain
  return hn::IfThenElseZero(hn::Gt(u, hn::Zero(df)), hn::Exp(df, hn::Mul(hn::Set(df, 0.5f * e), hn::Log(df, positive))));
}
template <bool kLibm>
HWY_INLINE VF pow_sqrt(VF u, VF e) {
  const DF df;
  if constexpr (kLibm) {
    HWY_ALIGN float ev[HWY_MAX_BYTES / 4];
    hn::Store(e, df, ev);
    return per_lane(u, [&](size_t i, float x) { return std::pow(std::sqrt(x), ev[i]); });
  }
  const VF positive = hn::IfThenElse(hn::Gt(u, hn::Zero(df)), u, hn::Set(df, 1.0f));
  return hn::IfThenElseZero(hn::Gt(u, hn::Zero(df)),
                            hn::Exp(df, hn::Mul(hn::Mul(hn::Set(df, 0.5f), e), hn::Log(df, positive))));
}

// shading::light_irradiance per lane: the irradiance and the direction to the light.
HWY_INLINE VF irradiance(const LightTerms& l, const V3& p, V3& to_light) {
  const DF df;
  const VF zero = hn::Zero(df);
  if (l.type == HS_LIGHT_TYPE_SUN) {
    to_light = set3(-l.direction);
    return hn::Set(df, l.power);
  }
  const V3 d = sub(set3(l.position), p);
  const VF r2 = glsl_max(dot(d, d), hn::Set(df, 1e-8f));
  const VF r = hn::Sqrt(r2);
  to_light = {hn::Div(d.x, r), hn::Div(d.y, r), hn::Div(d.z, r)};
  const V3 from_light = {hn::Neg(to_light.x), hn::Neg(to_light.y), hn::Neg(to_light.z)};
  if (l.type == HS_LIGHT_TYPE_POINT) return hn::Div(hn::Set(df, l.power), hn::Mul(hn::Set(df, 4.0f * shading::kPi), r2));
  if (l.type == HS_LIGHT_TYPE_SPOT) {
    const VF cos_axis = dot(from_light, set3(l.direction));
    VF att = cos_axis;
    const float smooth_width = (1.0f - l.cos_half) * l.spot_blend;
    const VF t = hn::Sub(cos_axis, hn::Set(df, l.cos_half));
    if (smooth_width > 0.0f) {
      const VF u = hn::Div(t, hn::Set(df, smooth_width));
      const VF smoothed = hn::Mul(att, hn::Mul(hn::Mul(u, u), hn::Sub(hn::Set(df, 3.0f), hn::Mul(hn::Set(df, 2.0f), u))));
      att = hn::IfThenElse(hn::Lt(t, hn::Set(df, smooth_width)), smoothed, att);
    }
    const VF e = hn::Mul(hn::Div(hn::Set(df, l.power), hn::Mul(hn::Set(df, 4.0f * shading::kPi), r2)), att);
    return hn::IfThenElse(hn::Le(cos_axis, hn::Set(df, l.cos_half)), zero, e);
  }
  const VF cos_emit = glsl_max(zero, dot(from_light, set3(l.direction)));
  return hn::Mul(hn::Div(hn::Set(df, l.power), hn::Mul(hn::Set(df, shading::kPi), r2)), cos_emit);
}

// texel::optical_depth_bins of K bins per lane at the gathered texels `base` (float index of each
// lane's texel), depth s: per bin the same division, compares and selects, summed in k's order.
HWY_INLINE VF bins_depth(const float* texels, int K, VI base, VF s) {
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  VF T = zero;
  const auto bin = [&](VF L, VF R, VF B) {
    const VF w = hn::Sub(R, L);
    const VF q = hn::Div(hn::Sub(s, L), w);
    const VF clamped = hn::IfThenElse(hn::Lt(q, zero), zero, hn::IfThenElse(hn::Gt(q, one), one, q));
    const VF step = hn::IfThenElseZero(hn::Gt(s, L), one);
    T = hn::Add(T, hn::Mul(B, hn::IfThenElse(hn::Gt(w, zero), clamped, step)));
  };
#if HWY_TARGET != HWY_SCALAR
  if (K % 2 == 0) {
    // Even K: two bins' L (R, B) are one aligned 64-bit word, gathered as pairs (half the elements)
    // and split into the two bins' vectors; the bins are still summed in k's order. Without the
    // taps' prefetch this made no difference (the gathers waited on misses); with it, it does.
    const hn::Repartition<int64_t, DF> d64;
    const hn::Half<DI> dh;
    const auto lo_at = hn::ShiftRight<1>(hn::PromoteTo(d64, hn::LowerHalf(dh, base)));
    const auto hi_at = hn::ShiftRight<1>(hn::PromoteTo(d64, hn::UpperHalf(dh, base)));
    const int64_t* words = reinterpret_cast<const int64_t*>(texels);
    const auto pair = [&](int at, VF& even, VF& odd) {
      const auto off = hn::Set(d64, int64_t(at / 2));
      const VF lo = hn::BitCast(df, hn::GatherIndex(d64, words, hn::Add(lo_at, off)));
      const VF hi = hn::BitCast(df, hn::GatherIndex(d64, words, hn::Add(hi_at, off)));
      even = hn::ConcatEven(df, hi, lo);
      odd = hn::ConcatOdd(df, hi, lo);
    };
    for (int k = 0; k < K; k += 2) {
      VF L0, L1, R0, R1, B0, B1;
      pair(HS_BINS_LEFT_AT(K) + k, L0, L1);
      pair(HS_BINS_RIGHT_AT(K) + k, R0, R1);
      pair(HS_BINS_WEIGHT_AT(K) + k, B0, B1);
      bin(L0, R0, B0);
      bin(L1, R1, B1);
    }
    return T;
  }
#endif
  for (int k = 0; k < K; ++k)
    bin(hn::GatherIndex(df, texels, hn::Add(base, hn::Set(di, HS_BINS_LEFT_AT(K) + k))),
        hn::GatherIndex(df, texels, hn::Add(base, hn::Set(di, HS_BINS_RIGHT_AT(K) + k))),
        hn::GatherIndex(df, texels, hn::Add(base, hn::Set(di, HS_BINS_WEIGHT_AT(K) + k))));
  return T;
}

// LightView::project and filtered_transmittance's footprint of a dc map per lane: the bilinear
// filter's origin (fx, fy), the receiver's biased depth s, and whether the receiver is on the map
// with s > 0 (else V = 1).
struct Footprint {
  VF fx, fy, s;
  MF on;
};
HWY_INLINE Footprint footprint(const MapLookup& map, const V3& p) {
  const DF df;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const LightView& view = map.view();
  const glm::mat4& m = view.view_matrix();
  // raster::world_to_view: (m0 x + m1 y) + (m2 z + m3), z negated.
  const auto row = [&](int c) {
    return hn::Add(hn::Add(hn::Mul(hn::Set(df, m[0][c]), p.x), hn::Mul(hn::Set(df, m[1][c]), p.y)),
                   hn::Add(hn::Mul(hn::Set(df, m[2][c]), p.z), hn::Set(df, m[3][c])));
  };
  VF x = row(0), y = row(1);
  const VF z = hn::Neg(row(2));
  // raster::light_sample: behind a perspective light, (-1e30, -1e30) at depth 0.
  MF behind = hn::FirstN(df, 0);
  if (view.perspective()) {
    behind = hn::Le(z, zero);
    const VF inv_z = hn::Div(one, z);
    x = hn::Mul(x, inv_z);
    y = hn::Mul(y, inv_z);
  }
  const int res = map.resolution();
  const VF half_res = hn::Set(df, 0.5f * float(res));
  const VF scale = hn::Set(df, view.scale());
  VF sx = hn::Add(hn::Mul(hn::Sub(x, hn::Set(df, view.center_x())), scale), half_res);
  VF sy = hn::Add(hn::Mul(hn::Sub(y, hn::Set(df, view.center_y())), scale), half_res);
  VF depth = hn::Div(hn::Sub(z, hn::Set(df, view.near_z())), hn::Set(df, view.far_z() - view.near_z()));
  sx = hn::IfThenElse(behind, hn::Set(df, -1e30f), sx);
  sy = hn::IfThenElse(behind, hn::Set(df, -1e30f), sy);
  depth = hn::IfThenElseZero(hn::Not(behind), depth);

  Footprint fp;
  fp.s = hn::Sub(depth, hn::Set(df, map.receiver_bias()));
  fp.fx = hn::Sub(sx, hn::Set(df, 0.5f));
  fp.fy = hn::Sub(sy, hn::Set(df, 0.5f));
  const VF fres = hn::Set(df, float(res)), minus_one = hn::Set(df, -1.0f);
  fp.on = hn::And(hn::Gt(fp.s, zero), hn::And(hn::And(hn::Gt(fp.fx, minus_one), hn::Gt(fp.fy, minus_one)),
                                                hn::And(hn::Lt(fp.fx, fres), hn::Lt(fp.fy, fres))));
  return fp;
}

// A hint to the cache: the texels (and opaque depths) of the lanes' four bilinear taps, two rows of
// two texels each (`stride` floats a texel), which taps_transmittance gathers for these points. The shading of the vectors before
// runs while they arrive (the gathers otherwise wait on their misses: a 1024^2 map of K = 4 is 48 MiB).
HWY_INLINE void prefetch_footprint(const MapLookup& map, size_t stride, const V3& p, bool with_opaque) {
  const DF df;
  const DI di;
  const int res = map.resolution();
  if (res < 2) return;  // a map of one texel stays in the cache
  const Footprint fp = footprint(map, p);
  if (hn::AllFalse(df, fp.on)) return;
  // The taps' origin clamped into the map, so every address lies in it (a hint only: off-map taps
  // are not gathered).
  const VI hi = hn::Set(di, res - 2), izero = hn::Zero(di);
  const VI x0 = hn::Min(hn::Max(hn::ConvertTo(di, hn::IfThenElseZero(fp.on, hn::Floor(fp.fx))), izero), hi);
  const VI y0 = hn::Min(hn::Max(hn::ConvertTo(di, hn::IfThenElseZero(fp.on, hn::Floor(fp.fy))), izero), hi);
  HWY_ALIGN int32_t texel[HWY_MAX_BYTES / 4];
  HWY_ALIGN int32_t on[HWY_MAX_BYTES / 4];
  hn::Store(hn::Add(hn::Mul(y0, hn::Set(di, res)), x0), di, texel);
  hn::Store(hn::VecFromMask(di, hn::RebindMask(di, fp.on)), di, on);
  const size_t row = size_t(res) * stride, last = 2 * stride - 1;  // a row's two texels: first and last float
  const float* texels = map.texels();
  const float* opaque = with_opaque ? map.opaque() : nullptr;
  for (size_t i = 0; i < hn::Lanes(df); ++i) {
    if (!on[i]) continue;
    const float* t = texels + size_t(texel[i]) * stride;
    hwy::Prefetch(t);
    hwy::Prefetch(t + last);
    hwy::Prefetch(t + row);
    hwy::Prefetch(t + row + last);
    if (opaque) {
      hwy::Prefetch(opaque + texel[i]);
      hwy::Prefetch(opaque + texel[i] + res + 1);
    }
  }
}

// MapLookup::transmittance through a vector lookup (with_opaque: a hair receiver, meshes' opaque
// depths count), in the lanes `want`; 1 elsewhere. LightView::project, then filtered_transmittance's
// bilinear filter of evaluated V over the four texels, its sum in the same order; depth(base, s, lit)
// is T(s) of the lanes' texels at float index `base` (`stride` floats a texel), needed in `lit`.
template <bool kLibm, class Depth>
HWY_INLINE VF taps_transmittance(const MapLookup& map, int texel_stride, const V3& p, MF want, bool with_opaque,
                                 const Depth& depth) {
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const Footprint fp = footprint(map, p);
  const VF s = fp.s, fx = fp.fx, fy = fp.fy;
  const int res = map.resolution();
  const MF on = hn::And(want, fp.on);
  if (hn::AllFalse(df, on)) return one;
  // Lanes not on get a footprint at texel (0, 0) whose results are dropped.
  const VF x0f = hn::IfThenElseZero(on, hn::Floor(fx)), y0f = hn::IfThenElseZero(on, hn::Floor(fy));
  const VF wx = hn::Sub(hn::IfThenElseZero(on, fx), x0f), wy = hn::Sub(hn::IfThenElseZero(on, fy), y0f);
  const VI x0 = hn::ConvertTo(di, x0f), y0 = hn::ConvertTo(di, y0f);
  const VI ires = hn::Set(di, res), izero = hn::Zero(di), stride = hn::Set(di, texel_stride);
  const float* opaque = with_opaque ? map.opaque() : nullptr;
  VF v = zero;
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const VF w = hn::Mul(i == 1 ? wx : hn::Sub(one, wx), j == 1 ? wy : hn::Sub(one, wy));
      const VI xi = hn::Add(x0, hn::Set(di, i)), yi = hn::Add(y0, hn::Set(di, j));
      const MF counts = hn::And(on, hn::Ne(w, zero));
      const MF inside = hn::RebindMask(
          df, hn::And(hn::And(hn::Not(hn::Lt(xi, izero)), hn::Not(hn::Lt(yi, izero))),
                      hn::And(hn::Lt(xi, ires), hn::Lt(yi, ires))));
      v = hn::IfThenElse(hn::AndNot(inside, counts), hn::Add(v, w), v);  // off the map: V = 1
      MF lit = hn::And(counts, inside);
      if (hn::AllFalse(df, lit)) continue;
      const VI texel = hn::IfThenElseZero(hn::RebindMask(di, lit), hn::Add(hn::Mul(yi, ires), xi));
      if (opaque) lit = hn::AndNot(hn::Gt(s, hn::GatherIndex(df, opaque, texel)), lit);  // behind a mesh: V = 0
      const VF T = depth(hn::Mul(texel, stride), s, lit);
      const VF V = hn::IfThenElse(hn::Eq(T, zero), one, exp_neg<kLibm>(T));
      v = hn::IfThenElse(lit, hn::Add(v, hn::Mul(w, V)), v);
    }
  return hn::IfThenElse(on, v, one);
}

// A dc or dc-fused map's: bins_depth over the gathered texels.
template <bool kLibm>
HWY_INLINE VF bins_transmittance(const MapLookup& map, const V3& p, MF want, bool with_opaque = true) {
  const int K = map.bins_k();
  const float* texels = map.texels();
  return taps_transmittance<kLibm>(map, HS_BINS_STRIDE(K), p, want, with_opaque,
                                   [&](VI base, VF s, MF) { return bins_depth(texels, K, base, s); });
}

// texel::dcplus_cdf of a Gaussian (no ramp) per lane: the step at mu where sigma is not > 0, else
// gaussian_cdf's (x - mu) / sigma, its index and interpolation, 0 and 1 beyond the table.
HWY_INLINE VF dcplus_cdf(const float* table, VF mu, VF sigma, VF x) {
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const VF u = hn::Div(hn::Sub(x, mu), sigma);
  const VF at = hn::Mul(hn::Add(u, hn::Set(df, texel::kCdfRange)),
                        hn::Set(df, float(texel::kCdfTableSize - 1) / (2.0f * texel::kCdfRange)));
  const MF low = hn::Le(at, zero), high = hn::Ge(at, hn::Set(df, float(texel::kCdfTableSize - 1)));
  // int(u) where the table is read (u > 0: truncation); 0 elsewhere, NaN included, so every index
  // lies in the table.
  // (floor(u) is float(int(u)) there: the index and the fraction without a convert between them.)
  const MF inside = hn::And(hn::Gt(at, zero), hn::Lt(at, hn::Set(df, float(texel::kCdfTableSize - 1))));
  const VF whole = hn::Floor(hn::IfThenElseZero(inside, at));
  const VI i = hn::ConvertTo(di, whole);
  const VF f = hn::Sub(at, whole);
  VF t0, t1;
#if HWY_TARGET != HWY_SCALAR
  // The entries i and i + 1 as one 64-bit word a lane (unaligned; half the gathered elements),
  // split into the two entries' vectors.
  const hn::Repartition<int64_t, DF> d64;
  const hn::Half<DI> dh;
  const auto bytes = [&](auto half) { return hn::ShiftLeft<2>(hn::PromoteTo(d64, half)); };
  const int64_t* words = reinterpret_cast<const int64_t*>(table);
  const VF lo = hn::BitCast(df, hn::GatherOffset(d64, words, bytes(hn::LowerHalf(dh, i))));
  const VF hi = hn::BitCast(df, hn::GatherOffset(d64, words, bytes(hn::UpperHalf(dh, i))));
  t0 = hn::ConcatEven(df, hi, lo);
  t1 = hn::ConcatOdd(df, hi, lo);
#else
  t0 = hn::GatherIndex(df, table, i), t1 = hn::GatherIndex(df, table, hn::Add(i, hn::Set(di, 1)));
#endif
  const VF v = hn::IfThenElse(high, one, hn::IfThenZeroElse(low, hn::Add(t0, hn::Mul(f, hn::Sub(t1, t0)))));
  return hn::IfThenElse(hn::Gt(sigma, zero), v, hn::IfThenElseZero(hn::Gt(x, mu), one));
}

// texel::occupancy_edge of cell j (0..64) per lane, kFormat's cells.
template <uint32_t kFormat>
HWY_INLINE VF occupancy_edge(VF z_min, VF z_max, VI j) {
  const DF df;
  const DI di;
  const VF range = hn::Sub(z_max, z_min);
  const VF cells = hn::Set(df, float(texel::kDcPlusCells));
  VF e;
  if constexpr ((kFormat & HS_DCPLUS_FRONT_CELLS) == 0u) {
    e = hn::Add(z_min, hn::Mul(hn::ConvertTo(df, j), hn::Div(range, cells)));
  } else {
    const VF one = hn::Set(df, 1.0f);
    const VF y = hn::Add(one, hn::Mul(hn::Set(df, texel::kDcPlusFrontP), hn::Div(hn::ConvertTo(df, j), cells)));
    const VF ex = hn::Div(hn::Sub(hn::Mul(y, y), one), hn::Set(df, texel::kDcPlusFrontA));
    e = hn::Add(z_min, hn::Mul(ex, range));
  }
  return hn::IfThenElse(hn::RebindMask(df, hn::Lt(j, hn::Set(di, texel::kDcPlusCells))), e, z_max);
}

// The index of the one set bit of p per lane (p a power of two, 2^31 included): its float's exponent.
HWY_INLINE VI bit_index(VI p) {
  const DF df;
  const DI di;
  const VI biased = hn::And(hn::ShiftRight<23>(hn::BitCast(di, hn::ConvertTo(df, p))), hn::Set(di, 0xff));
  return hn::Sub(biased, hn::Set(di, 127));
}

// IEEE binary16 in the low 16 bits of h to float per lane: texel::half_value's bits.
HWY_INLINE VF half_value(VI h) {
  const DF df;
  const DI di;
  const VI sign = hn::ShiftLeft<16>(hn::And(h, hn::Set(di, 0x8000)));
  const VI e = hn::And(hn::ShiftRight<10>(h), hn::Set(di, 0x1f)), m = hn::And(h, hn::Set(di, 0x3ff));
  const VI subnormal = hn::Or(hn::BitCast(di, hn::Mul(hn::ConvertTo(df, m), hn::Set(df, 5.9604644775390625e-8f))), sign);
  const VI special = hn::Or(hn::Or(sign, hn::Set(di, 0x7f800000)), hn::ShiftLeft<13>(m));
  const VI normal = hn::Or(sign, hn::Or(hn::ShiftLeft<23>(hn::Add(e, hn::Set(di, 112))), hn::ShiftLeft<13>(m)));
  const VI r = hn::IfThenElse(hn::Eq(e, hn::Zero(di)), subnormal,
                              hn::IfThenElse(hn::Eq(e, hn::Set(di, 31)), special, normal));
  return hn::BitCast(df, r);
}

// The run walk's queue of (lane, cluster, run) terms (dcplus_depth): pushed from the walk in step
// as each run's adding lanes, evaluated a vector of terms at a time, and summed into the lanes'
// total and front one term at a time in the order pushed.
struct RunQueue {
  static constexpr size_t kCapacity = 512;  // terms; a push writes a whole vector past n
  HWY_ALIGN float mu[kCapacity + HWY_MAX_BYTES / 4], sigma[kCapacity + HWY_MAX_BYTES / 4];
  HWY_ALIGN float a[kCapacity + HWY_MAX_BYTES / 4], b[kCapacity + HWY_MAX_BYTES / 4];
  HWY_ALIGN float s[kCapacity + HWY_MAX_BYTES / 4];
  HWY_ALIGN int32_t sum[kCapacity + HWY_MAX_BYTES / 4];  // k * lanes + lane
  size_t n = 0;

  HWY_INLINE void push(MF adds, VF mu_k, VF sigma_k, VF a_r, VF b_r, VF s_l, VI sum_k) {
    const DF df;
    const DI di;
    hn::StoreU(hn::Compress(mu_k, adds), df, mu + n);
    hn::StoreU(hn::Compress(sigma_k, adds), df, sigma + n);
    hn::StoreU(hn::Compress(a_r, adds), df, a + n);
    hn::StoreU(hn::Compress(b_r, adds), df, b + n);
    hn::StoreU(hn::Compress(s_l, adds), df, s + n);
    hn::StoreU(hn::Compress(sum_k, hn::RebindMask(di, adds)), di, sum + n);
    n += hn::CountTrue(df, adds);
  }

  // The walk's adds for the queued terms: total += Fb - Fa; front += (s >= b ? Fb : Fs) - Fa where
  // s > a (+0 elsewhere: front starts at +0 and so is never -0, and x + +0 is x).
  HWY_INLINE void flush(const float* cdf, float* total, float* front) {
    const DF df;
    const size_t N = hn::Lanes(df);
    HWY_ALIGN float dt[kCapacity + HWY_MAX_BYTES / 4], df_[kCapacity + HWY_MAX_BYTES / 4];
    for (size_t i = 0; i < n; i += N) {
      const MF in = hn::FirstN(df, n - i);
      const VF m = hn::MaskedLoad(in, df, mu + i), sd = hn::MaskedLoad(in, df, sigma + i);
      const VF ra = hn::MaskedLoad(in, df, a + i), rb = hn::MaskedLoad(in, df, b + i);
      const VF sl = hn::MaskedLoad(in, df, s + i);
      const VF Fa = dcplus_cdf(cdf, m, sd, ra), Fb = dcplus_cdf(cdf, m, sd, rb);
      hn::Store(hn::Sub(Fb, Fa), df, dt + i);
      const MF past = hn::Gt(sl, ra), within = hn::AndNot(hn::Ge(sl, rb), past);  // a < s < b: F(s)
      const VF Fs = hn::AllFalse(df, within) ? Fb : dcplus_cdf(cdf, m, sd, sl);
      const VF part = hn::Sub(hn::IfThenElse(within, Fs, Fb), Fa);
      hn::Store(hn::IfThenElseZero(past, part), df, df_ + i);
    }
    for (size_t i = 0; i < n; ++i) total[sum[i]] += dt[i], front[sum[i]] += df_[i];
    n = 0;
  }
};

// MapLookup's dc-plus kernel (visibility_map.cpp's dcplus_depth_words: texel::dcplus_decode and
// dcplus_optical_depth for a format without ramps) per lane, at the lanes' texels `base` (float
// indices), depth s, needed in `lit` (0 elsewhere). Each lane runs the kernel's operations on its
// operands in their order, so T(s) is its float: the decode from the gathered words (unorm16 and
// binary16 by bits), the reach [lo, hi] and the flat tails' 0 and 1, the run walk as a loop over the
// lanes' runs in step (lane by lane the runs come in the kernel's order: word 0's, then word 1's), a
// cluster's run a term queued (RunQueue) and added in that order, a lane leaving the walk at the
// first run whose front edge lies behind every walking cluster's hi (as the kernel stops), and the
// sum over the clusters in k's order.
// Not inlined: the taps, lights and formats would each carry a copy.
template <int K, uint32_t kFormat>
HWY_NOINLINE VF dcplus_depth(const float* texels, const float* cdf, VI base, VF s, MF lit) {
  static_assert((kFormat & HS_DCPLUS_RAMP) == 0u, "ramps take texel::dcplus_optical_depth");
  constexpr bool kOccupancy = (kFormat & HS_DCPLUS_OCCUPANCY) != 0u;
  constexpr int c = HS_DCPLUS_CLUSTERS_AT;
  const DF df;
  const DI di;
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const auto word = [&](int at) { return hn::GatherIndex(df, texels, hn::Add(base, hn::Set(di, at))); };
  const VF z_min = word(HS_DCPLUS_Z_MIN_AT), z_max = word(HS_DCPLUS_Z_MAX_AT);
  const MF filled = hn::And(lit, hn::Ge(z_max, z_min));  // else no fragment: T = 0
  if (hn::AllFalse(df, filled)) return zero;
  VF mu[K], sigma[K], W[K];
  if constexpr ((kFormat & HS_DCPLUS_Q16) != 0u) {
    const VF range = hn::Sub(z_max, z_min);
    const VI low16 = hn::Set(di, 0xffff);
    const VF unorm = hn::Set(df, 65535.0f);
    for (int k = 0; k < K; ++k) {
      const VI w = hn::BitCast(di, word(c + k));
      mu[k] = hn::Add(z_min, hn::Mul(hn::Div(hn::ConvertTo(df, hn::And(w, low16)), unorm), range));
      sigma[k] = hn::Mul(hn::Div(hn::ConvertTo(df, hn::And(hn::ShiftRight<16>(w), low16)), unorm), range);
    }
    for (int i = 0; i < (K + 1) / 2; ++i) {
      const VI w = hn::BitCast(di, word(c + K + i));
      W[2 * i] = half_value(hn::And(w, low16));
      if (2 * i + 1 < K) W[2 * i + 1] = half_value(hn::And(hn::ShiftRight<16>(w), low16));
    }
  } else {
    for (int k = 0; k < K; ++k) mu[k] = word(c + k), sigma[k] = word(c + K + k), W[k] = word(c + 2 * K + k);
  }
  MF counted[K];  // k < n: the clusters up to the last one with weight, as the kernel takes
  MF later = hn::FirstN(df, 0);
  for (int k = K - 1; k >= 0; --k) {
    later = hn::Or(later, hn::Gt(W[k], zero));
    counted[k] = hn::And(later, filled);
  }
  VF Fs[K], lo[K], hi[K];
  MF walk[K];  // the kernel's walk[k]: s within the cluster's reach
  MF walking = hn::FirstN(df, 0);
  const VF inf = hn::Set(df, std::numeric_limits<float>::infinity());
  VF hi_max = hn::Neg(inf);
  for (int k = 0; k < K; ++k) {
    const VF reach = hn::IfThenElseZero(hn::Gt(sigma[k], zero), hn::Mul(hn::Set(df, 1.01f * texel::kCdfRange), sigma[k]));
    lo[k] = hn::Sub(mu[k], reach), hi[k] = hn::Add(mu[k], reach);
    const MF behind = hn::Gt(s, hi[k]), before = hn::Lt(s, lo[k]);
    walk[k] = hn::AndNot(hn::Or(behind, before), counted[k]);
    Fs[k] = hn::IfThenElseZero(behind, one);
    if (hn::AllFalse(df, walk[k])) continue;
    // With bits, a walking cluster's F(s) is needed only for its run that holds s (evaluated in
    // the queue) and where its masked F falls back on F(s) (after the walk).
    if constexpr (!kOccupancy) Fs[k] = hn::IfThenElse(walk[k], dcplus_cdf(cdf, mu[k], sigma[k], s), Fs[k]);
    walking = hn::Or(walking, walk[k]);
    const MF raises = hn::AndNot(hn::Le(hi[k], hi_max), walk[k]);
    hi_max = hn::IfThenElse(raises, hn::IfThenElse(hn::Eq(hi[k], hi[k]), hi[k], inf), hi_max);
  }
  VF total[K], front[K];
  for (int k = 0; k < K; ++k) total[k] = zero, front[k] = zero;
  if constexpr (kOccupancy) {
    if (!hn::AllFalse(df, walking)) {
      // A lane's (run, cluster) terms are queued and evaluated a full vector at a time (in step,
      // about 2 of 16 lanes added at each run and cluster on Sintel). The sums are then taken in
      // queue order, which is each lane's run order, so every total and front is the walk's float.
      HWY_ALIGN float total_of[K * HWY_MAX_BYTES / 4] = {}, front_of[K * HWY_MAX_BYTES / 4] = {};
      RunQueue queue;
      const VI lane = hn::Iota(di, 0);
      const size_t N = hn::Lanes(df);
      const MI none = hn::Not(hn::RebindMask(di, walking));
      // Each lane's bits still to walk in its current word, the next word's, and the current
      // word's first cell.
      VI bits = hn::IfThenZeroElse(none, hn::BitCast(di, word(HS_DCPLUS_BITS_AT(K, kFormat))));
      VI next_bits = hn::IfThenZeroElse(none, hn::BitCast(di, word(HS_DCPLUS_BITS_AT(K, kFormat) + 1)));
      VI cell0 = hn::Zero(di);
      const VI izero = hn::Zero(di), thirty_two = hn::Set(di, 32);
      for (;;) {
        const MI spent = hn::Eq(bits, izero);  // the word walked: on to the next (none after word 1)
        bits = hn::IfThenElse(spent, next_bits, bits);
        next_bits = hn::IfThenZeroElse(spent, next_bits);
        cell0 = hn::IfThenElse(spent, thirty_two, cell0);
        const MI active = hn::Ne(bits, izero);
        if (hn::AllFalse(di, active)) break;
        // The lowest run of set bits: from bit `first` to `end` (exclusive). bits + lowest carries
        // through the run (to 0 where it ends at bit 31) and leaves it cleared by the And.
        const VI lowest = hn::And(bits, hn::Neg(bits));
        const VI carried = hn::Add(bits, lowest);
        const VI first = bit_index(lowest);
        const VI end = hn::IfThenElse(hn::Eq(carried, izero), thirty_two,
                                      bit_index(hn::And(carried, hn::Neg(carried))));
        bits = hn::And(bits, carried);
        const VF a = occupancy_edge<kFormat>(z_min, z_max, hn::Add(cell0, first));
        const MF run = hn::RebindMask(df, active);
        const MF stop = hn::And(run, hn::Gt(a, hi_max));  // this run and every later one lie behind
        const MI stopped = hn::RebindMask(di, stop);
        bits = hn::IfThenZeroElse(stopped, bits);
        next_bits = hn::IfThenZeroElse(stopped, next_bits);
        const MF go = hn::AndNot(stop, run);
        if (hn::AllFalse(df, go)) continue;
        const VF b = occupancy_edge<kFormat>(z_min, z_max, hn::Add(cell0, end));
        if (queue.n + K * N > RunQueue::kCapacity) queue.flush(cdf, total_of, front_of);
        for (int k = 0; k < K; ++k) {
          const MF adds = hn::And(hn::And(go, walk[k]), hn::Not(hn::Or(hn::Lt(b, lo[k]), hn::Gt(a, hi[k]))));
          if (hn::AllFalse(df, adds)) continue;
          queue.push(adds, mu[k], sigma[k], a, b, s, hn::Add(lane, hn::Set(di, int32_t(k * N))));
        }
      }
      queue.flush(cdf, total_of, front_of);
      for (int k = 0; k < K; ++k) {
        total[k] = hn::Load(df, total_of + k * N), front[k] = hn::Load(df, front_of + k * N);
        const MF unmasked = hn::AndNot(hn::Gt(total[k], hn::Set(df, texel::kDcPlusMinMaskedMass)), walk[k]);
        if (!hn::AllFalse(df, unmasked)) Fs[k] = hn::IfThenElse(unmasked, dcplus_cdf(cdf, mu[k], sigma[k], s), Fs[k]);
      }
    }
  }
  VF T = zero;
  for (int k = 0; k < K; ++k) {
    VF f = Fs[k];
    if constexpr (kOccupancy) {
      const MF masked = hn::And(walk[k], hn::Gt(total[k], hn::Set(df, texel::kDcPlusMinMaskedMass)));
      f = hn::IfThenElse(masked, hn::Div(front[k], total[k]), f);
    }
    T = hn::IfThenElse(counted[k], hn::Add(T, hn::Mul(W[k], f)), T);
  }
  return T;
}

// The dc-plus (K, format) pairs with a vector form: every format without ramps at K 4 and 8 (8 the
// default; others look up per lane). The callback gets dcplus_depth<K, F> as a depth(base, s, lit).
#define HS_DCPLUS_SIMD_FORMATS(K, X)                                                                 \
  X(K, 0u)                                                                                           \
  X(K, HS_DCPLUS_Q16)                                                                                \
  X(K, HS_DCPLUS_OCCUPANCY) X(K, HS_DCPLUS_OCCUPANCY | HS_DCPLUS_Q16)                                \
  X(K, HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS) X(K, HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS | HS_DCPLUS_Q16)
template <class F>
HWY_INLINE bool with_dcplus_depth(const MapLookup& map, const F& f) {
  const float* texels = map.texels();
  const float* cdf = map.cdf_table();
  const uint32_t key = uint32_t(map.dcplus_k()) << 8 | map.dcplus_format();
  switch (key) {
#define HS_DCPLUS_SIMD_CASE(K, FORMAT)                                                                   \
  case uint32_t(K) << 8 | (FORMAT):                                                                      \
    f(HS_DCPLUS_STRIDE(K, FORMAT),                                                                       \
      [&](VI base, VF s, MF lit) { return dcplus_depth<K, FORMAT>(texels, cdf, base, s, lit); });       \
    return true;
    HS_DCPLUS_SIMD_FORMATS(4, HS_DCPLUS_SIMD_CASE)
    HS_DCPLUS_SIMD_FORMATS(8, HS_DCPLUS_SIMD_CASE)
#undef HS_DCPLUS_SIMD_CASE
    default: return false;
  }
}

// A dc-plus map's with a vector form: dcplus_depth over the gathered texels.
template <bool kLibm>
HWY_INLINE VF dcplus_transmittance(const MapLookup& map, const V3& p, MF want, bool with_opaque) {
  VF v = hn::Set(DF(), 1.0f);
  with_dcplus_depth(map, [&](int stride, const auto& depth) {
    v = taps_transmittance<kLibm>(map, stride, p, want, with_opaque, depth);
  });
  return v;
}

// The lookups of maps without a vector form here, through MapLookup per lane.
HWY_INLINE VF lane_transmittance(const MapLookup& map, const V3& p, MF want, bool with_opaque = true) {
  const DF df;
  HWY_ALIGN float px[HWY_MAX_BYTES / 4], py[HWY_MAX_BYTES / 4], pz[HWY_MAX_BYTES / 4];
  HWY_ALIGN int32_t wanted[HWY_MAX_BYTES / 4];
  hn::Store(p.x, df, px);
  hn::Store(p.y, df, py);
  hn::Store(p.z, df, pz);
  const DI di;
  hn::Store(hn::VecFromMask(di, hn::RebindMask(di, want)), di, wanted);
  return per_lane(hn::Set(df, 1.0f), [&](size_t i, float one) {
    return wanted[i] ? map.transmittance(glm::vec3(px[i], py[i], pz[i]), with_opaque) : one;
  });
}

// How a map is looked up here: through bins_depth (dc, dc-fused), dcplus_depth, or per lane.
enum class VectorLookup { PerLane, Bins, DcPlus };
// The floats a texel of the vector lookups: 0 for the others.
HWY_INLINE int vector_stride(const MapLookup& map) {
  if (map.bins_k() != 0) return HS_BINS_STRIDE(map.bins_k());
  int stride = 0;
  with_dcplus_depth(map, [&](int texel_stride, const auto&) { stride = texel_stride; });
  return stride;
}
// Which one, where the int32 gather indices reach every float of the map.
HWY_INLINE VectorLookup vector_lookup(const MapLookup& map) {
  const int stride = vector_stride(map);
  if (stride == 0) return VectorLookup::PerLane;
  const uint64_t floats = uint64_t(map.resolution()) * uint64_t(map.resolution()) * uint64_t(stride);
  if (floats >= uint64_t(std::numeric_limits<int32_t>::max())) return VectorLookup::PerLane;
  return map.bins_k() != 0 ? VectorLookup::Bins : VectorLookup::DcPlus;
}
template <bool kLibm>
HWY_INLINE VF light_transmittance(const MapLookup& map, VectorLookup how, const V3& p, MF want, bool with_opaque) {
  switch (how) {
    case VectorLookup::Bins: return bins_transmittance<kLibm>(map, p, want, with_opaque);
    case VectorLookup::DcPlus: return dcplus_transmittance<kLibm>(map, p, want, with_opaque);
    case VectorLookup::PerLane: break;
  }
  return lane_transmittance(map, p, want, with_opaque);
}

// The first n lanes' radiance and V (the e-weighted average of each light's, 1 where none
// reaches) into out[0, n).
HWY_INLINE void store_shaded(const V3& radiance, VF e_sum, VF ev_sum, size_t n, glm::vec4* out) {
  const DF df;
  HWY_ALIGN float lanes[4][HWY_MAX_BYTES / 4];
  const VF visibility = hn::IfThenElse(hn::Gt(e_sum, hn::Zero(df)), hn::Div(ev_sum, e_sum), hn::Set(df, 1.0f));
  hn::Store(radiance.x, df, lanes[0]);
  hn::Store(radiance.y, df, lanes[1]);
  hn::Store(radiance.z, df, lanes[2]);
  hn::Store(visibility, df, lanes[3]);
  for (size_t i = 0; i < n; ++i) out[i] = glm::vec4(lanes[0][i], lanes[1][i], lanes[2][i], lanes[3][i]);
}

template <bool kLibm>
void shade_records(const ResolveShading& f, const ShadeRecord* records, size_t count, glm::vec4* out) {
  const DF df;
  const DI di;
  const size_t N = hn::Lanes(df);
  static_assert(sizeof(ShadeRecord) == 3 * sizeof(float), "records gathered as 3 words");
  static_assert(sizeof(HairShading) == 5 * sizeof(float), "hair shading gathered as 5 floats");
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const float* world = &f.world[0].x;
  const float* hair = &f.hair_shading[0].color.x;
  const V3 view_back = set3(-f.view_direction);
  const V3 eye = set3(f.eye);
  const float inv_pi = 1.0f / shading::kPi;
  // A vector's records: their first points, their segments and their points on them.
  struct Loaded {
    VI p0;
    V3 AB, P;
  };
  const auto load = [&](size_t r0) {
    const size_t n = std::min(N, count - r0);
    // Lanes past the end repeat the first record, whose results are not stored.
    const VI lane = hn::IfThenElseZero(hn::FirstN(di, n), hn::Iota(di, 0));
    const VI word = hn::Mul(lane, hn::Set(di, 3));
    const float* rec = reinterpret_cast<const float*>(records + r0);
    const VF t = hn::GatherIndex(df, rec + 1, word);
    Loaded v;
    v.p0 = hn::GatherIndex(di, reinterpret_cast<const int32_t*>(rec) + 2, word);
    const VI a_at = hn::Mul(v.p0, hn::Set(di, 3));
    const V3 A = {hn::GatherIndex(df, world, a_at), hn::GatherIndex(df, world + 1, a_at),
                  hn::GatherIndex(df, world + 2, a_at)};
    const V3 B = {hn::GatherIndex(df, world + 3, a_at), hn::GatherIndex(df, world + 4, a_at),
                  hn::GatherIndex(df, world + 5, a_at)};
    v.AB = sub(B, A);
    v.P = add(A, scale(v.AB, t));
    return v;
  };
  // Software pipelined: a vector's records are loaded and their light-map taps prefetched kAhead
  // vectors before it is shaded, so that their misses overlap the arithmetic in between.
  // Each light's lookup, decided once for the call.
  VectorLookup how[kMaxResolveLights];
  int stride[kMaxResolveLights];
  for (size_t l = 0; l < f.light_count && l < kMaxResolveLights; ++l) {
    how[l] = f.lights[l].map ? vector_lookup(*f.lights[l].map) : VectorLookup::PerLane;
    stride[l] = f.lights[l].map ? vector_stride(*f.lights[l].map) : 0;
  }
  const auto lookup_of = [&](size_t l) {
    return l < kMaxResolveLights ? how[l] : vector_lookup(*f.lights[l].map);
  };
  const auto prefetch = [&](const V3& P) {
    for (size_t l = 0; l < f.light_count && l < kMaxResolveLights; ++l)
      if (how[l] != VectorLookup::PerLane) prefetch_footprint(*f.lights[l].map, size_t(stride[l]), P, true);
  };
  // The vectors loaded ahead, a ring: vector i at ahead[i % kAhead]. Two ahead: the fewest
  // shade_records samples of one to four ahead (all within 3 % of each other).
  constexpr size_t kAhead = 2;
  Loaded ahead[kAhead];
  for (size_t i = 0; i < kAhead && i * N < count; ++i) {
    ahead[i] = load(i * N);
    prefetch(ahead[i].P);
  }
  for (size_t r0 = 0, i = 0; r0 < count; r0 += N, ++i) {
    const size_t n = std::min(N, count - r0);
    const Loaded here = ahead[i % kAhead];
    if (r0 + kAhead * N < count) {
      ahead[i % kAhead] = load(r0 + kAhead * N);
      prefetch(ahead[i % kAhead].P);
    }
    const VI p0 = here.p0;
    const V3 AB = here.AB, P = here.P;
    const V3 T = normalize(AB);
    const V3 E = f.perspective ? normalize(sub(eye, P)) : view_back;
    V3 color;
    VF exponent1, exponent2;
    if (f.hair_objects == 1) {
      color = set3(f.hair_shading[0].color);
      exponent1 = hn::Set(df, f.hair_shading[0].exponent1);
      exponent2 = hn::Set(df, f.hair_shading[0].exponent2);
    } else {
      const VI object = hn::GatherIndex(di, reinterpret_cast<const int32_t*>(f.point_object), p0);
      const VI at = hn::Mul(object, hn::Set(di, 5));
      color = {hn::GatherIndex(df, hair, at), hn::GatherIndex(df, hair + 1, at), hn::GatherIndex(df, hair + 2, at)};
      exponent1 = hn::GatherIndex(df, hair + 3, at);
      exponent2 = hn::GatherIndex(df, hair + 4, at);
    }
    // shade(): each light that reaches adds colour x (e V) x BRDF, and e and e V to the V average.
    V3 radiance = {zero, zero, zero};
    VF e_sum = zero, ev_sum = zero;
    for (size_t l = 0; l < f.light_count; ++l) {
      const ResolveLight& light = f.lights[l];
      V3 L;
      const VF e = irradiance(light.terms, P, L);
      const MF reaches = hn::Not(hn::Le(e, zero));  // the scalar loop's `if (e <= 0) continue`
      if (hn::AllFalse(df, reaches)) continue;
      VF v = one;
      if (light.map) v = light_transmittance<kLibm>(*light.map, lookup_of(l), P, reaches, true);
      // shading::kajiya_kay.
      const VF tl = dot(T, L);
      const VF sin_tl = hn::Sqrt(glsl_max(zero, hn::Sub(one, hn::Mul(tl, tl))));
      const VF th = dot(T, normalize(add(L, E)));
      const VF x1 = glsl_min(one, glsl_max(hn::Set(df, -1.0f), hn::Add(th, hn::Set(df, -0.08f))));
      const VF x2 = glsl_min(one, glsl_max(hn::Set(df, -1.0f), hn::Add(th, hn::Set(df, 0.12f))));
      const VF u1 = glsl_max(zero, hn::Sub(one, hn::Mul(x1, x1)));
      const VF u2 = glsl_max(zero, hn::Sub(one, hn::Mul(x2, x2)));
      VF spec1, spec2;
      if (f.hair_objects == 1) {
        spec1 = hn::Mul(hn::Set(df, 0.12f), pow_sqrt<kLibm>(u1, f.hair_shading[0].exponent1));
        spec2 = hn::Mul(hn::Set(df, 0.35f), pow_sqrt<kLibm>(u2, f.hair_shading[0].exponent2));
      } else {
        spec1 = hn::Mul(hn::Set(df, 0.12f), pow_sqrt<kLibm>(u1, exponent1));
        spec2 = hn::Mul(hn::Set(df, 0.35f), pow_sqrt<kLibm>(u2, exponent2));
      }
      const VF ipi = hn::Set(df, inv_pi);
      const VF ev = hn::Mul(e, v);
      const auto channel = [&](VF c, float light_c, VF sum) {
        const VF kk = hn::Mul(hn::Add(hn::Add(hn::Mul(c, sin_tl), spec1), hn::Mul(c, spec2)), ipi);
        return hn::IfThenElse(reaches, hn::Add(sum, hn::Mul(hn::Mul(hn::Set(df, light_c), ev), kk)), sum);
      };
      radiance.x = channel(color.x, light.color.x, radiance.x);
      radiance.y = channel(color.y, light.color.y, radiance.y);
      radiance.z = channel(color.z, light.color.z, radiance.z);
      e_sum = hn::IfThenElse(reaches, hn::Add(e_sum, e), e_sum);
      ev_sum = hn::IfThenElse(reaches, hn::Add(ev_sum, ev), ev_sum);
    }
    store_shaded(radiance, e_sum, ev_sum, n, out + r0);
  }
}

// The mesh surfaces' shade(): per light that reaches, colour x (e V) x Lambert, V without the meshes'
// opaque depths (a mesh receiver), and e and e V to the V average.
template <bool kLibm>
void shade_surfaces(const ResolveLight* lights, size_t light_count, const SurfacePoint* points, size_t count,
                    glm::vec4* out) {
  const DF df;
  const DI di;
  const size_t N = hn::Lanes(df);
  static_assert(sizeof(SurfacePoint) == 9 * sizeof(float), "surface points gathered as 9 floats");
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f), pi = hn::Set(df, shading::kPi);
  for (size_t r0 = 0; r0 < count; r0 += N) {
    const size_t n = std::min(N, count - r0);
    // Lanes past the end repeat the first point, whose results are not stored.
    const VI at = hn::Mul(hn::IfThenElseZero(hn::FirstN(di, n), hn::Iota(di, 0)), hn::Set(di, 9));
    const float* base = &points[r0].p.x;
    const auto field = [&](int c) { return hn::GatherIndex(df, base + c, at); };
    const V3 P = {field(0), field(1), field(2)}, Nrm = {field(3), field(4), field(5)};
    const V3 albedo = {field(6), field(7), field(8)};
    V3 radiance = {zero, zero, zero};
    VF e_sum = zero, ev_sum = zero;
    for (size_t l = 0; l < light_count; ++l) {
      const ResolveLight& light = lights[l];
      V3 L;
      const VF e = irradiance(light.terms, P, L);
      const MF reaches = hn::Not(hn::Le(e, zero));
      if (hn::AllFalse(df, reaches)) continue;
      VF v = one;
      if (light.map) v = light_transmittance<kLibm>(*light.map, vector_lookup(*light.map), P, reaches, false);
      // shading::lambert: albedo x (max(0, n.L) / pi).
      const VF cos_pi = hn::Div(glsl_max(zero, dot(Nrm, L)), pi);
      const VF ev = hn::Mul(e, v);
      const auto channel = [&](VF a, float light_c, VF sum) {
        return hn::IfThenElse(reaches, hn::Add(sum, hn::Mul(hn::Mul(hn::Set(df, light_c), ev), hn::Mul(a, cos_pi))),
                              sum);
      };
      radiance.x = channel(albedo.x, light.color.x, radiance.x);
      radiance.y = channel(albedo.y, light.color.y, radiance.y);
      radiance.z = channel(albedo.z, light.color.z, radiance.z);
      e_sum = hn::IfThenElse(reaches, hn::Add(e_sum, e), e_sum);
      ev_sum = hn::IfThenElse(reaches, hn::Add(ev_sum, ev), ev_sum);
    }
    store_shaded(radiance, e_sum, ev_sum, n, out + r0);
  }
}

// One pixel's fragments against its dc or dc-fused eye texel (L[K], R[K], B[K]), a fragment a lane:
// per bin MapLookup::bins_depth's operations (R - L, the division, the clamp's selects, the step, the
// product; the branch on R - L is per texel, so scalar here) and the sequential sum over the bins, so
// T is its float; then resolve_weight's a exp(-T), exp(-0) taken as exactly 1 as libm gives it.
template <bool kLibm>
void eye_weights(const float* texel, int K, const float* depth, const float* a, size_t n, float* T_out,
                 float* w_out) {
  const DF df;
  const size_t N = hn::Lanes(df);
  const VF zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  HWY_ALIGN float tail[3][HWY_MAX_BYTES / 4];
  for (size_t j0 = 0; j0 < n; j0 += N) {
    const size_t m = std::min(N, n - j0);
    VF s, alpha;
    if (m == N) {
      s = hn::LoadU(df, depth + j0), alpha = hn::LoadU(df, a + j0);
    } else {
      for (size_t j = 0; j < N; ++j) tail[0][j] = j < m ? depth[j0 + j] : 0.0f, tail[1][j] = j < m ? a[j0 + j] : 0.0f;
      s = hn::Load(df, tail[0]), alpha = hn::Load(df, tail[1]);
    }
    VF T = zero;
    for (int k = 0; k < K; ++k) {
      const float L = texel[HS_BINS_LEFT_AT(K) + k], w = texel[HS_BINS_RIGHT_AT(K) + k] - L;
      const VF vL = hn::Set(df, L);
      VF f;
      if (w > 0.0f) {
        const VF q = hn::Div(hn::Sub(s, vL), hn::Set(df, w));
        f = hn::IfThenElse(hn::Lt(q, zero), zero, hn::IfThenElse(hn::Gt(q, one), one, q));
      } else {
        f = hn::IfThenElseZero(hn::Gt(s, vL), one);
      }
      T = hn::Add(T, hn::Mul(hn::Set(df, texel[HS_BINS_WEIGHT_AT(K) + k]), f));
    }
    const VF weight = hn::Mul(alpha, hn::IfThenElse(hn::Eq(T, zero), one, exp_neg<kLibm>(T)));
    if (m == N) {
      hn::StoreU(T, df, T_out + j0), hn::StoreU(weight, df, w_out + j0);
    } else {
      hn::Store(T, df, tail[0]), hn::Store(weight, df, tail[1]);
      for (size_t j = 0; j < m; ++j) T_out[j0 + j] = tail[0][j], w_out[j0 + j] = tail[1][j];
    }
  }
}

void EyeWeights(const float* texel, int K, const float* depth, const float* a, size_t n, float* T_out, float* w_out,
                ResolveMath math) {
  if (math == ResolveMath::Libm)
    eye_weights<true>(texel, K, depth, a, n, T_out, w_out);
  else
    eye_weights<false>(texel, K, depth, a, n, T_out, w_out);
}

void ShadeSurfaces(const ResolveLight* lights, size_t light_count, const SurfacePoint* points, size_t count,
                   glm::vec4* out, ResolveMath math) {
  if (math == ResolveMath::Libm)
    shade_surfaces<true>(lights, light_count, points, count, out);
  else
    shade_surfaces<false>(lights, light_count, points, count, out);
}

void ShadeRecords(const ResolveShading& f, const ShadeRecord* records, size_t count, glm::vec4* out, ResolveMath math) {
  if (math == ResolveMath::Libm)
    shade_records<true>(f, records, count, out);
  else
    shade_records<false>(f, records, count, out);
}

bool DcPlusDepth(const MapLookup& map, const uint32_t* texel, const float* s, size_t n, float* T) {
  const DF df;
  const DI di;
  const size_t N = hn::Lanes(df);
  HWY_ALIGN int32_t at[HWY_MAX_BYTES / 4];
  HWY_ALIGN float depth_at[HWY_MAX_BYTES / 4], out[HWY_MAX_BYTES / 4];
  return with_dcplus_depth(map, [&](int stride, const auto& depth) {
    for (size_t j0 = 0; j0 < n; j0 += N) {
      const size_t m = std::min(N, n - j0);
      for (size_t j = 0; j < N; ++j) {  // lanes past the end at texel 0, dropped
        at[j] = j < m ? int32_t(texel[j0 + j]) * stride : 0;
        depth_at[j] = j < m ? s[j0 + j] : 0.0f;
      }
      hn::Store(depth(hn::Load(di, at), hn::Load(df, depth_at), hn::FirstN(df, m)), df, out);
      for (size_t j = 0; j < m; ++j) T[j0 + j] = out[j];
    }
  });
}

const char* ResolveTargetName() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace hs::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace hs::cpu {

HWY_EXPORT(ShadeRecords);
HWY_EXPORT(ResolveTargetName);
HWY_EXPORT(ShadeSurfaces);
HWY_EXPORT(EyeWeights);
HWY_EXPORT(DcPlusDepth);

bool dcplus_depth_simd(const MapLookup& map, const uint32_t* texel, const float* s, size_t n, float* T) {
  return HWY_DYNAMIC_DISPATCH(DcPlusDepth)(map, texel, s, n, T);
}

void shade_surfaces_simd(const ResolveLight* lights, size_t light_count, const SurfacePoint* points, size_t count,
                         glm::vec4* out, ResolveMath math) {
  HWY_DYNAMIC_DISPATCH(ShadeSurfaces)(lights, light_count, points, count, out, math);
}

void shade_records_simd(const ResolveShading& frame, const ShadeRecord* records, size_t count, glm::vec4* out,
                        ResolveMath math) {
  HWY_DYNAMIC_DISPATCH(ShadeRecords)(frame, records, count, out, math);
}

void eye_weights_simd(const float* texel, int K, const float* depth, const float* a, size_t n, float* T_front,
                      float* w, ResolveMath math) {
  HWY_DYNAMIC_DISPATCH(EyeWeights)(texel, K, depth, a, n, T_front, w, math);
}

const char* resolve_simd_target_name() { return HWY_DYNAMIC_DISPATCH(ResolveTargetName)(); }

namespace {
// The CPU's best target, read as the library loads, before a test forces another.
const int64_t kBestTarget = [] {
  const int64_t targets = hwy::SupportedTargets() & HWY_TARGETS;
  return targets & -targets;
}();
}  // namespace

bool resolve_simd_pays() { return kBestTarget != HWY_SCALAR && kBestTarget != HWY_EMU128; }

}  // namespace hs::cpu
#endif  // HWY_ONCE
