// rasterize_tile_into with Highway: the operations of SegmentRaster::rasterize_segment and
// shaders/segment_raster_shared.h, lane by lane, in the same order and with the same roundings, so
// every fragment is the scalar one to the bit (the build never contracts into FMAs; min and max
// keep GLSL's operand order, which decides the sign of a zero result).
//
// Per (segment, tile) entry: the segment is staged by the shared scalar stage_segment; the row
// spans of its rows are computed a vector of rows at a time; the texels of all its spans are packed
// into one candidate list (a row holds 4.4 texels on average, so packing fills 90 % of 8 lanes
// against 53 % per row); then each vector of candidates gets its fragment, CDF lookups as gathers
// (skipped where every kept lane lies off the table) and both branches of optical_weight blended,
// and the kept lanes are compressed into the output.
#include "cpu/tile_raster_simd.h"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <memory>

#ifndef HS_TILE_RASTER_SIMD_ONCE
#define HS_TILE_RASTER_SIMD_ONCE
namespace hs::cpu {
namespace {
// texel::gaussian_cdf's table as (value, slope) pairs, slope = t[i + 1] - t[i] rounded as
// gaussian_cdf rounds it: one 8-byte gather per lane and lookup instead of two 4-byte ones.
struct CdfPairs {
  alignas(64) float pair[2 * (texel::kCdfTableSize - 1)];
  explicit CdfPairs(const float* table) {
    for (int i = 0; i + 1 < texel::kCdfTableSize; ++i) pair[2 * i] = table[i], pair[2 * i + 1] = table[i + 1] - table[i];
  }
};
// The pairs of `table`: the library's own table is paired once per process; another (none today)
// is paired into `local`.
const float* cdf_pairs(const float* table, std::unique_ptr<CdfPairs>& local) {
  static const CdfPairs library(texel::gaussian_cdf_table().value);
  if (table == texel::gaussian_cdf_table().value) return library.pair;
  local = std::make_unique<CdfPairs>(table);
  return local->pair;
}
}  // namespace
}  // namespace hs::cpu
#endif

#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "cpu/tile_raster_simd.cpp"
// One target fewer to compile: CPUs with SSSE3 but not SSE4.1 (before 2008) run the portable one.
#ifndef HWY_DISABLED_TARGETS
#define HWY_DISABLED_TARGETS HWY_SSSE3
#endif
#include <hwy/foreach_target.h>  // IWYU pragma: keep
#include <hwy/cache_control.h>
#include <hwy/highway.h>

HWY_BEFORE_NAMESPACE();
namespace hs::cpu {
namespace HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

// GLSL's min(x, y) = y < x ? y : x and max(x, y) = x < y ? y : x (shared_lang.h). The operand
// order decides max(-0, 0) and so a fragment's t. x86's minps(a, b) is a < b ? a : b and
// maxps(a, b) a > b ? a : b (the second operand on ties and NaN), which Highway's Min and Max are
// on x86, so there the operands are swapped into one instruction; elsewhere it is written out.
#if HWY_ARCH_X86 && HWY_TARGET != HWY_SCALAR && HWY_TARGET != HWY_EMU128
template <class V>
HWY_INLINE V GlslMin(V x, V y) {
  return hn::Min(y, x);
}
template <class V>
HWY_INLINE V GlslMax(V x, V y) {
  return hn::Max(y, x);
}
#else
template <class V>
HWY_INLINE V GlslMin(V x, V y) {
  return hn::IfThenElse(hn::Lt(y, x), y, x);
}
template <class V>
HWY_INLINE V GlslMax(V x, V y) {
  return hn::IfThenElse(hn::Lt(x, y), y, x);
}
#endif

// raster::clip_to: int(min(max(v, lo), hi)), v integral here.
template <class DF, class VF = hn::Vec<DF>>
HWY_INLINE hn::Vec<hn::RebindToSigned<DF>> ClipTo(DF df, VF v, int lo, int hi) {
  return hn::ConvertTo(hn::RebindToSigned<DF>(), GlslMin(GlslMax(v, hn::Set(df, float(lo))), hn::Set(df, float(hi))));
}

// texel::gaussian_cdf: table lookup with linear interpolation, each lane's (value, slope) pair
// gathered as one 8-byte entry.
// Lanes outside `keep` are never used: where every kept lane lies off the table (exactly 0 or 1),
// the gathers are skipped.
template <class DF, class VF = hn::Vec<DF>>
HWY_INLINE VF GaussianCdf(DF df, const float* HWY_RESTRICT pairs, VF x, hn::Mask<DF> keep) {
  const hn::RebindToSigned<DF> di;
  constexpr int kLast = texel::kCdfTableSize - 1;
  const VF u = hn::Mul(hn::Add(x, hn::Set(df, texel::kCdfRange)), hn::Set(df, float(kLast) / (2.0f * texel::kCdfRange)));
  const auto below = hn::Le(u, hn::Zero(df)), above = hn::Ge(u, hn::Set(df, float(kLast)));
  // A NaN lane is neither below nor above, so it takes the gathers as the reference takes its lookup.
  if (hn::AllFalse(df, hn::AndNot(hn::Or(below, above), keep))) return hn::IfThenElseZero(above, hn::Set(df, 1.0f));
  // int(u) for u in (0, kLast); other lanes are replaced by 0 or 1 below and only need an index
  // inside the table.
  const auto i = hn::Min(hn::Max(hn::ConvertTo(di, u), hn::Zero(di)), hn::Set(di, kLast - 1));
  const VF f = hn::Sub(u, hn::ConvertTo(df, i));
#if HWY_TARGET == HWY_SCALAR
  const int32_t k = hn::GetLane(i);
  const VF value = hn::Set(df, pairs[2 * k]), slope = hn::Set(df, pairs[2 * k + 1]);
#else
  const hn::Repartition<uint64_t, DF> d64;
  const hn::Repartition<int64_t, DF> di64;
  const hn::Half<decltype(di)> di_half;
  const uint64_t* HWY_RESTRICT entries = reinterpret_cast<const uint64_t*>(pairs);
  const VF lo = hn::BitCast(df, hn::GatherIndex(d64, entries, hn::PromoteTo(di64, hn::LowerHalf(di_half, i))));
  const VF hi = hn::BitCast(df, hn::GatherIndex(d64, entries, hn::PromoteTo(di64, hn::UpperHalf(di_half, i))));
  const VF value = hn::ConcatEven(df, hi, lo), slope = hn::ConcatOdd(df, hi, lo);
#endif
  const VF v = hn::Add(value, hn::Mul(f, slope));
  return hn::IfThenZeroElse(below, hn::IfThenElse(above, hn::Set(df, 1.0f), v));
}

// texel::optical_weight's branches, `a` already clamped. Taylor series, innermost term first.
template <class DF, class VF = hn::Vec<DF>>
HWY_INLINE VF OpticalWeightTaylor(DF df, VF a) {
  VF s = hn::Mul(a, hn::Set(df, 1.0f / 9.0f));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 8.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 7.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 6.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 5.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 4.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 3.0f), s));
  s = hn::Mul(a, hn::Add(hn::Set(df, 1.0f / 2.0f), s));
  return hn::Mul(a, hn::Add(hn::Set(df, 1.0f), s));
}
// -ln(1 - a) from the exponent and the mantissa's atanh series.
template <class DF, class VF = hn::Vec<DF>>
HWY_INLINE VF OpticalWeightLog(DF df, VF a) {
  const hn::RebindToSigned<DF> di;
  const hn::RebindToUnsigned<DF> du;
  const VF x = hn::Sub(hn::Set(df, 1.0f), a);
  auto bits = hn::BitCast(du, x);
  auto e = hn::Sub(hn::BitCast(di, hn::And(hn::ShiftRight<23>(bits), hn::Set(du, 0xffu))), hn::Set(di, 126));
  bits = hn::Or(hn::And(bits, hn::Set(du, 0x807fffffu)), hn::Set(du, 126u << 23));
  VF m = hn::BitCast(df, bits);
  const auto low = hn::Lt(m, hn::Set(df, 0.70710678f));
  m = hn::IfThenElse(low, hn::Mul(m, hn::Set(df, 2.0f)), m);
  e = hn::IfThenElse(hn::RebindMask(di, low), hn::Sub(e, hn::Set(di, 1)), e);
  const VF u = hn::Div(hn::Sub(m, hn::Set(df, 1.0f)), hn::Add(m, hn::Set(df, 1.0f)));
  const VF u2 = hn::Mul(u, u);
  VF q = hn::Mul(u2, hn::Set(df, 1.0f / 9.0f));
  q = hn::Mul(u2, hn::Add(hn::Set(df, 1.0f / 7.0f), q));
  q = hn::Mul(u2, hn::Add(hn::Set(df, 0.2f), q));
  q = hn::Mul(u2, hn::Add(hn::Set(df, 1.0f / 3.0f), q));
  const VF ln_m = hn::Mul(hn::Mul(hn::Set(df, 2.0f), u), hn::Add(hn::Set(df, 1.0f), q));
  return hn::Neg(hn::Add(hn::Mul(hn::ConvertTo(df, e), hn::Set(df, 0.69314718056f)), ln_m));
}

// texel::optical_weight, both branches computed and blended (skipping the branch no lane takes
// measured slower: 70 % of the vectors on Sintel need both, and the rest mispredicted).
template <class DF, class VF = hn::Vec<DF>>
HWY_INLINE VF OpticalWeight(DF df, VF a) {
  const VF max_a = hn::Set(df, texel::kMaxFragmentOpacity);
  a = GlslMin(max_a, a);  // a < max_a ? a : max_a
  const auto small = hn::Lt(a, hn::Set(df, 0.1f));
  return hn::IfThenElse(small, OpticalWeightTaylor(df, a), OpticalWeightLog(df, a));
}

// Highway 1.0.3's AVX2 Compress copies its 1 KiB table of lane indices onto the stack at every call
// (a constexpr array that is not static), which took a fifth of the time with 3 to 6 compressions
// per vector. Here the table is static and each vector's permutation is computed once and applied
// to every array. Entry m: the indices of the set bits of m, 4 bits each, lowest lane first.
struct PackedCompressIndices {
  uint32_t packed[256];
  constexpr PackedCompressIndices() : packed() {
    for (int m = 0; m < 256; ++m)
      for (int lane = 0, k = 0; lane < 8; ++lane)
        if ((m >> lane) & 1) packed[m] |= uint32_t(lane) << (4 * k++);
  }
};
static constexpr PackedCompressIndices kPackedCompress{};

// Moves the kept lanes of float vectors (and, bit-cast, int32 ones) to the front, in order.
template <class DF>
class LaneCompressor {
 public:
  // Targets where Highway's own Compress is a native instruction or needs no table: AVX-512,
  // 4 lanes and 1 lane; the packed table covers 8.
  static constexpr bool kTable = HWY_TARGET == HWY_AVX2;
  LaneCompressor(DF df, hn::Mask<DF> keep) : keep_(keep) {
    if constexpr (kTable) {
      const hn::RebindToUnsigned<DF> du;
      uint8_t bits[8] = {};
      hn::StoreMaskBits(df, keep, bits);
      const auto packed = hn::Set(du, kPackedCompress.packed[bits[0]]);
      const auto lane = hn::And(hn::Shr(packed, hn::ShiftLeft<2>(hn::Iota(du, 0))), hn::Set(du, 7u));
      indices_ = hn::IndicesFromVec(df, lane);
    }
  }
  hn::Vec<DF> operator()(hn::Vec<DF> v) const {
    if constexpr (kTable) return hn::TableLookupLanes(v, indices_);
    else return hn::Compress(v, keep_);
  }
  template <class V>
  V bits(V v) const {
    const DF df;
    return hn::BitCast(hn::DFromV<V>(), (*this)(hn::BitCast(df, v)));
  }

 private:
  using Indices = decltype(hn::IndicesFromVec(DF(), hn::Zero(hn::RebindToUnsigned<DF>())));
  hn::Mask<DF> keep_;
  Indices indices_{};
};

// Candidates of one segment in one tile: at most 16 rows of 16 texels, plus a vector of slack for
// the last (partial) vector's stores and loads.
constexpr int kMaxCandidates = kTileSize * kTileSize;
constexpr int kSlack = 64;
constexpr size_t kMaxLanes = HWY_MAX_BYTES / sizeof(float);

// The texels [bx0, bx1) x [by0, by1) of `tile` (the whole tile, or a band of a dense one);
// texels are numbered within the tile.
bool RasterizeBandInto(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                       TileFragments& out) {
  const hn::ScalableTag<float> df;
  const hn::RebindToSigned<decltype(df)> di;
  const hn::RebindToUnsigned<decltype(df)> du;
  const hn::Rebind<uint16_t, decltype(di)> du16;
  using VF = hn::Vec<decltype(df)>;
  using VI = hn::Vec<decltype(di)>;
  const int N = int(hn::Lanes(df));

  const int width = raster.width();
  const int tile_x = int(tile % uint32_t(raster.tiles_x())) * kTileSize;
  const int tile_y = int(tile / uint32_t(raster.tiles_x())) * kTileSize;
  const float support = raster.support();
  const float inv_sigma = 1.0f / raster.sigma();
  std::unique_ptr<CdfPairs> local_pairs;
  const float* HWY_RESTRICT cdf = cdf_pairs(raster.cdf_table(), local_pairs);
  const float* HWY_RESTRICT opaque = raster.opaque_depth();
  const ProjectedPoint* HWY_RESTRICT points = raster.points().data();
  const uint32_t* HWY_RESTRICT first_point = raster.segments().data();
  const uint32_t* HWY_RESTRICT entries = raster.tile_segments().data();
  const uint32_t begin = raster.tile_offsets()[tile], end = raster.tile_offsets()[tile + 1];

  const size_t capacity = out.capacity();
  const bool wide = out.wide();
  size_t count = 0;

  HWY_ALIGN int32_t row_lo[kTileSize + kSlack], row_hi[kTileSize + kSlack];
  HWY_ALIGN int32_t cand_x[kMaxCandidates + kSlack], cand_y[kMaxCandidates + kSlack];

  const VF half = hn::Set(df, 0.5f), zero = hn::Zero(df), one = hn::Set(df, 1.0f);
  const VI tile_x0 = hn::Set(di, tile_x), tile_y0 = hn::Set(di, tile_y);
  const VI core_bit = hn::Set(di, int32_t(TileFragments::kCoreBit));
  // Iota of a constant is a constant; Iota(di, variable) goes through memory (a stall on AVX-512).
  const VI lane_index = hn::Iota(di, 0);
  // Row spans, relative to p0 (row_span's lo and hi before the slabs cut them).
  const float lo_x = float(bx0) + 0.5f, hi_x = float(bx1) - 0.5f;
  constexpr uint32_t kPrefetchAhead = 4;

  for (uint32_t entry = begin; entry < end; ++entry) {
    if (entry + kPrefetchAhead < end) hwy::Prefetch(points + first_point[entries[entry + kPrefetchAhead]]);
    const uint32_t seg = entries[entry];
    const uint32_t first = first_point[seg];
    const raster::StagedSegment s =
        raster::stage_segment(points[first], points[first + 1], first, support, bx0, by0, bx1, by1);
    const int rows = s.y_hi - s.y_lo;
    if (rows <= 0) continue;  // seen end-on, or outside the tile's rows

    // Row spans (raster::row_span), a vector of rows at a time.
    const VF p0x = hn::Set(df, s.p0.x), p0y = hn::Set(df, s.p0.y);
    const VF ux = hn::Set(df, s.ux), uy = hn::Set(df, s.uy), reach = hn::Set(df, s.reach);
    const VF neg_support = hn::Set(df, -support), len_plus_support = hn::Set(df, s.len + support);
    const bool across_slab = std::fabs(s.uy) > 1e-6f, along_slab = std::fabs(s.ux) > 1e-6f;
    for (int r = 0; r < rows; r += N) {
      const VF cy = hn::Sub(hn::Add(hn::ConvertTo(df, hn::Add(lane_index, hn::Set(di, s.y_lo + r))), half), p0y);
      VF lo = hn::Set(df, lo_x - s.p0.x), hi = hn::Set(df, hi_x - s.p0.x);
      auto empty = hn::Lt(zero, zero);
      if (across_slab) {
        const VF cy_ux = hn::Mul(cy, ux);
        const VF a = hn::Div(hn::Sub(cy_ux, reach), uy), b = hn::Div(hn::Add(cy_ux, reach), uy);
        lo = GlslMax(lo, GlslMin(a, b));
        hi = GlslMin(hi, GlslMax(a, b));
      } else {
        empty = hn::Gt(hn::Abs(cy), reach);
      }
      if (along_slab) {
        const VF cy_uy = hn::Mul(cy, uy);
        const VF a = hn::Div(hn::Sub(neg_support, cy_uy), ux), b = hn::Div(hn::Sub(len_plus_support, cy_uy), ux);
        lo = GlslMax(lo, GlslMin(a, b));
        hi = GlslMin(hi, GlslMax(a, b));
      }
      empty = hn::Or(empty, hn::Gt(lo, hi));
      const VI x_lo = ClipTo(df, hn::Ceil(hn::Sub(hn::Add(lo, p0x), half)), bx0, bx1);
      const VI x_hi = ClipTo(df, hn::Add(hn::Floor(hn::Sub(hn::Add(hi, p0x), half)), one), bx0, bx1);
      hn::StoreU(x_lo, di, row_lo + r);
      hn::StoreU(hn::IfThenElse(hn::RebindMask(di, empty), x_lo, x_hi), di, row_hi + r);
    }

    // Every row's texels, in row order, packed into one list.
    int n = 0;
    // Without branches on the span (an empty row's stores are overwritten by the next row's, or
    // land in the slack): a span of at most 16 texels is one vector on AVX-512, and the skip of
    // empty rows mispredicted.
    for (int r = 0; r < rows; ++r) {
      const int span = std::max(row_hi[r] - row_lo[r], 0);
      const VI x = hn::Add(lane_index, hn::Set(di, row_lo[r])), y = hn::Set(di, s.y_lo + r);
      int k = 0;
      do {
        hn::StoreU(hn::Add(x, hn::Set(di, k)), di, cand_x + n + k);
        hn::StoreU(y, di, cand_y + n + k);
        k += N;
      } while (k < span);
      n += span;
    }
    if (n == 0) continue;
    // The last vector's lanes past n evaluate a real texel (the first), so no lane sees garbage.
    hn::StoreU(hn::Set(di, cand_x[0]), di, cand_x + n);
    hn::StoreU(hn::Set(di, cand_y[0]), di, cand_y + n);

    // Each candidate's fragment (raster::fragment_at), then rasterize_segment's mesh test.
    const VF len = hn::Set(df, s.len), inv_len = hn::Set(df, s.inv_len);
    const VF support_v = hn::Set(df, support), len_minus_support = hn::Set(df, s.len - support);
    const VF inv_sigma_v = hn::Set(df, inv_sigma);
    const VF w0 = hn::Set(df, s.p0.width), dw = hn::Set(df, s.p1.width - s.p0.width);
    const VF o0 = hn::Set(df, s.p0.opacity), dop = hn::Set(df, s.p1.opacity - s.p0.opacity);
    const bool perspective = s.p0.inv_z != 1.0f || s.p1.inv_z != 1.0f;
    const VF q0 = hn::Set(df, s.p0.inv_z), dq = hn::Set(df, s.p1.inv_z - s.p0.inv_z);
    const VF z0 = hn::Set(df, perspective ? s.p0.depth * s.p0.inv_z : s.p0.depth);
    const VF dz = hn::Set(df, perspective ? s.p1.depth * s.p1.inv_z - s.p0.depth * s.p0.inv_z : s.p1.depth - s.p0.depth);
    for (int c = 0; c < n; c += N) {
      const VI xi = hn::LoadU(di, cand_x + c), yi = hn::LoadU(di, cand_y + c);
      const VF cx = hn::Sub(hn::Add(hn::ConvertTo(df, xi), half), p0x);
      const VF cy = hn::Sub(hn::Add(hn::ConvertTo(df, yi), half), p0y);
      const VF along = hn::Add(hn::Mul(cx, ux), hn::Mul(cy, uy));
      const VF across = hn::Abs(hn::Sub(hn::Mul(cx, uy), hn::Mul(cy, ux)));
      const auto outside =
          hn::Or(hn::Or(hn::Lt(along, neg_support), hn::Gt(along, len_plus_support)), hn::Gt(across, reach));
      auto keep = hn::AndNot(outside, hn::FirstN(df, size_t(n - c)));
      if (hn::AllFalse(df, keep)) continue;
      const VF t = GlslMin(GlslMax(hn::Mul(along, inv_len), zero), one);
      const VF half_width = hn::Mul(half, hn::Add(w0, hn::Mul(t, dw)));
      const VF opacity = hn::Add(o0, hn::Mul(t, dop));
      const VF cover_across = hn::Sub(GaussianCdf(df, cdf, hn::Mul(hn::Sub(half_width, across), inv_sigma_v), keep),
                                      GaussianCdf(df, cdf, hn::Mul(hn::Sub(hn::Neg(half_width), across), inv_sigma_v), keep));
      // Near the ends the box along the segment is convolved too; elsewhere its factor is 1.
      const auto near_end = hn::Not(hn::And(hn::Gt(along, support_v), hn::Lt(along, len_minus_support)));
      VF cover_along = one;
      if (!hn::AllFalse(df, hn::And(near_end, keep)))
        cover_along = hn::IfThenElse(near_end,
                                     hn::Sub(GaussianCdf(df, cdf, hn::Mul(hn::Sub(len, along), inv_sigma_v), hn::And(near_end, keep)),
                                             GaussianCdf(df, cdf, hn::Mul(hn::Neg(along), inv_sigma_v), hn::And(near_end, keep))),
                                     one);
      const VF a = hn::Mul(hn::Mul(opacity, cover_across), cover_along);
      keep = hn::AndNot(hn::Lt(a, hn::Set(df, raster::kMinFragmentOpacity)), keep);
      const VF depth = perspective ? hn::Div(hn::Add(z0, hn::Mul(t, dz)), hn::Add(q0, hn::Mul(t, dq)))
                                   : hn::Add(z0, hn::Mul(t, dz));
      if (opaque) {  // hidden behind a mesh
        const VF mesh = hn::GatherIndex(df, opaque, hn::Add(hn::Mul(yi, hn::Set(di, width)), xi));
        keep = hn::AndNot(hn::Gt(depth, mesh), keep);
      }
      if (hn::AllFalse(df, keep)) continue;
      const VF b = OpticalWeight(df, a);
      const auto core = hn::And(hn::Le(across, GlslMax(half_width, half)),
                                hn::And(hn::Ge(along, zero), hn::Lt(along, len)));
      const VI texel = hn::Or(hn::Add(hn::ShiftLeft<4>(hn::Sub(yi, tile_y0)), hn::Sub(xi, tile_x0)),
                              hn::IfThenElseZero(hn::RebindMask(di, core), core_bit));

      const size_t kept = hn::CountTrue(df, keep);
      const LaneCompressor<decltype(df)> compress(df, keep);
      const VF depth_kept = compress(depth), b_kept = compress(b);
      const auto texel_kept = hn::DemoteTo(du16, compress.bits(texel));
      if (count + size_t(N) <= capacity) {  // room for whole vectors: straight into out
        hn::StoreU(depth_kept, df, out.depth + count);
        hn::StoreU(b_kept, df, out.b + count);
        hn::StoreU(texel_kept, du16, out.texel + count);
        if (wide) {
          hn::StoreU(compress(a), df, out.a + count);
          hn::StoreU(compress(t), df, out.t + count);
          hn::StoreU(hn::Set(du, seg), du, out.segment + count);
        }
      } else {  // the buffer's last lanes: through a scratch vector, or overflow
        if (count + kept > capacity) return false;
        HWY_ALIGN float lane_f[2][kMaxLanes];
        HWY_ALIGN uint16_t lane_texel[kMaxLanes];
        hn::Store(depth_kept, df, lane_f[0]);
        hn::Store(b_kept, df, lane_f[1]);
        hn::StoreU(texel_kept, du16, lane_texel);
        std::memcpy(out.depth + count, lane_f[0], kept * sizeof(float));
        std::memcpy(out.b + count, lane_f[1], kept * sizeof(float));
        std::memcpy(out.texel + count, lane_texel, kept * sizeof(uint16_t));
        if (wide) {
          hn::Store(compress(a), df, lane_f[0]);
          hn::Store(compress(t), df, lane_f[1]);
          std::memcpy(out.a + count, lane_f[0], kept * sizeof(float));
          std::memcpy(out.t + count, lane_f[1], kept * sizeof(float));
          for (size_t k = 0; k < kept; ++k) out.segment[count + k] = seg;
        }
      }
      count += kept;
    }
  }
  out.count = count;
  return true;
}

bool RasterizeTileInto(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  const int tx0 = int(tile % uint32_t(raster.tiles_x())) * kTileSize;
  const int ty0 = int(tile / uint32_t(raster.tiles_x())) * kTileSize;
  return RasterizeBandInto(raster, tile, tx0, ty0, std::min(tx0 + kTileSize, raster.width()),
                           std::min(ty0 + kTileSize, raster.height()), out);
}

const char* CurrentTargetName() { return hwy::TargetName(HWY_TARGET); }

}  // namespace HWY_NAMESPACE
}  // namespace hs::cpu
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
namespace hs::cpu {

HWY_EXPORT(RasterizeTileInto);
HWY_EXPORT(RasterizeBandInto);
HWY_EXPORT(CurrentTargetName);

bool rasterize_tile_into_simd(const SegmentRaster& raster, uint32_t tile, TileFragments& out) {
  return HWY_DYNAMIC_DISPATCH(RasterizeTileInto)(raster, tile, out);
}

bool rasterize_band_into_simd(const SegmentRaster& raster, uint32_t tile, int bx0, int by0, int bx1, int by1,
                              TileFragments& out) {
  return HWY_DYNAMIC_DISPATCH(RasterizeBandInto)(raster, tile, bx0, by0, bx1, by1, out);
}

namespace {
std::atomic<bool>& scalar_flag() {
  static std::atomic<bool> flag{[] {
    const char* v = std::getenv("HS_RASTER");
    if (v && std::strcmp(v, "scalar") == 0) return true;
    // Highway's portable target, one lane computing both branches of everything, is slower than
    // the reference (46 against 28 core-ns per fragment on Sintel): CPUs without SSE4 run that.
    const int64_t best = hwy::SupportedTargets() & HWY_TARGETS & -(hwy::SupportedTargets() & HWY_TARGETS);
    return best == HWY_SCALAR || best == HWY_EMU128;
  }()};
  return flag;
}
}  // namespace

void set_scalar_raster(bool scalar) { scalar_flag().store(scalar, std::memory_order_relaxed); }
bool scalar_raster() { return scalar_flag().load(std::memory_order_relaxed); }

std::vector<int64_t> simd_raster_targets() { return hwy::SupportedAndGeneratedTargets(); }

void force_simd_raster_target(int64_t target) { hwy::SetSupportedTargetsForTest(target); }

const char* simd_raster_target_name() { return HWY_DYNAMIC_DISPATCH(CurrentTargetName)(); }
const char* simd_target_name(int64_t target) { return hwy::TargetName(target); }

}  // namespace hs::cpu
#endif  // HWY_ONCE
