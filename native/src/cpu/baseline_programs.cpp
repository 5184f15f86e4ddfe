#include "cpu/baseline_programs.h"

#include <algorithm>
#include <string>
#include <vector>

#include <tbb/enumerable_thread_specific.h>

#include "core/error.h"
#include "shadow/baseline_math.h"

namespace hs::cpu {
namespace {

// Stage numbering as in cpu_backend.cpp: 0 rasterize, pass i at i + 1, then the caller's stage.
int stage_of(size_t pass) { return int(pass) + 1; }

class BaselineTiles : public TileWork {
 public:
  BaselineTiles(const MethodPlan& method_plan, const Settings& settings, VisibilityMap& out, TileWork* after)
      : plan(method_plan), st(settings), lay(method_plan.layout), map(out), after_(after) {}
  void run(TileContext& t) override {
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      pass(t, plan.passes[i]);
      t.lap(stage_of(i));
    }
    if (after_) {
      after_->run(t);
      t.lap(stage_of(plan.passes.size()));
    }
  }

 protected:
  virtual void pass(TileContext& t, const PassPlan& p) = 0;
  [[noreturn]] void unplanned(const PassPlan& p) const {
    fail(Status::Internal, std::string("the CPU has no '") + p.name + "' pass for " + method_name(plan.method));
  }
  float* texel(size_t global) const { return map.texels.data() + global * size_t(lay.stride); }
  // Pass 1 of occ, moments and fom: the texel's nearest and farthest fragment, into the map and
  // into the tile's z_min, z_max.
  void depth_range(TileContext& t, float* z_min, float* z_max, float* b_max) {
    t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
      float lo = kNoFragmentDepth, hi = -1.0f, bm = 0.0f;
      for (uint32_t j = 0; j < s.n; ++j)
        lo = std::min(lo, s.depth[j]), hi = std::max(hi, s.depth[j]), bm = std::max(bm, s.b[j]);
      z_min[l] = lo, z_max[l] = hi;
      if (b_max) b_max[l] = bm;
      texel(g)[lay.z_min] = lo, texel(g)[lay.z_max] = hi;
    });
  }
  const MethodPlan& plan;
  const Settings& st;
  const TexelLayout& lay;
  VisibilityMap& map;

 private:
  TileWork* after_;
};

// occ: pass 1 the range and the largest b; pass 2 a fragment's b into its bit's slab, and its
// bit set when b > occ_threshold x the largest b (Sintorn & Assarsson's threshold on opacity;
// here on b, which orders fragments the same way).
class OccTiles final : public BaselineTiles {
 public:
  using BaselineTiles::BaselineTiles;

 private:
  void pass(TileContext& t, const PassPlan& p) override {
    float* const z_min = t.texel_state(3 * size_t(kTileTexels));
    float* const z_max = z_min + kTileTexels;
    float* const b_max = z_max + kTileTexels;
    const int M = lay.layers, bits = lay.occ_bits;
    switch (p.id) {
      case PassId::OccRange: depth_range(t, z_min, z_max, b_max); break;
      case PassId::OccBits:
        t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
          float* tx = texel(g);
          float* B = tx + lay.weights;
          float* words = tx + lay.bits;
          for (uint32_t j = 0; j < s.n; ++j) {
            const int bit = baseline::occ_bit(z_min[l], z_max[l], bits, s.depth[j]);
            B[baseline::occ_slab_of_bit(bit, bits, M)] += s.b[j];
            if (baseline::occ_sets_bit(s.b[j], st.occ_threshold, b_max[l])) baseline::occ_set_bit(words, bit);
          }
        });
        break;
      default: unplanned(p);
    }
  }
};

// avsm: one pass. The fragments are inserted per texel in raster order (segments by index, rows
// within a segment), the order a GPU with ordered per-pixel read-modify-write (rasterizer-ordered
// views, as Salvi et al. used) sees them in; a sweep in that order with the curves in tile-local
// state gives every texel the same sequence for any thread count.
class AvsmTiles final : public BaselineTiles {
 public:
  using BaselineTiles::BaselineTiles;

 private:
  void pass(TileContext& t, const PassPlan& p) override {
    if (p.id != PassId::AvsmNodes) unplanned(p);
    std::vector<baseline::AvsmCurve>& curves = curves_.local();
    curves.assign(size_t(kTileTexels), baseline::AvsmCurve{});
    const int N = lay.layers;
    t.sweep([&](const TileFragment& f) { baseline::avsm_insert(curves[f.local], N, f.depth, f.b); });
    t.texels([&](uint32_t l, size_t g) {
      const baseline::AvsmCurve& c = curves[l];
      float* depth = texel(g) + lay.node_depth;
      float* T = texel(g) + lay.weights;
      const float total = c.n ? c.T[c.n - 1] : 0.0f;
      for (int i = 0; i < N; ++i) {
        depth[i] = i < c.n ? c.depth[i] : kNoFragmentDepth;
        T[i] = i < c.n ? c.T[i] : total;
      }
    });
  }
  tbb::enumerable_thread_specific<std::vector<baseline::AvsmCurve>> curves_;
};

// moments: pass 1 the range; pass 2 the power moments about it, summed in double and stored
// normalised by b0 in float (as a GPU would keep them).
class MomentsTiles final : public BaselineTiles {
 public:
  using BaselineTiles::BaselineTiles;

 private:
  void pass(TileContext& t, const PassPlan& p) override {
    float* const z_min = t.texel_state(2 * size_t(kTileTexels));
    float* const z_max = z_min + kTileTexels;
    const int m = lay.layers;
    switch (p.id) {
      case PassId::DepthRange: depth_range(t, z_min, z_max, nullptr); break;
      case PassId::MomentsSums:
        t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
          double sums[2 * baseline::kMaxMomentPairs + 1] = {};
          const bool range = z_max[l] > z_min[l];  // else one depth: a step, no moments needed
          for (uint32_t j = 0; j < s.n; ++j)
            baseline::moments_add(sums, m, range ? baseline::moment_z(z_min[l], z_max[l], s.depth[j]) : 0.0,
                                  s.b[j]);
          float* b = texel(g) + lay.weights;
          b[0] = float(sums[0]);
          for (int j = 1; j <= m; ++j) b[j] = sums[0] > 0.0 ? float(sums[j] / sums[0]) : 0.0f;
        });
        break;
      default: unplanned(p);
    }
  }
};

// fom: pass 1 the range; pass 2 the Fourier coefficients over it (summed in double).
class FomTiles final : public BaselineTiles {
 public:
  using BaselineTiles::BaselineTiles;

 private:
  void pass(TileContext& t, const PassPlan& p) override {
    float* const z_min = t.texel_state(2 * size_t(kTileTexels));
    float* const z_max = z_min + kTileTexels;
    const int N = lay.layers;
    switch (p.id) {
      case PassId::DepthRange: depth_range(t, z_min, z_max, nullptr); break;
      case PassId::FomSums:
        t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
          double a[kMaxFomCoefficients + 1] = {}, sn[kMaxFomCoefficients] = {};
          const bool range = z_max[l] > z_min[l];
          for (uint32_t j = 0; j < s.n; ++j)
            baseline::fom_add(a, sn, N, range ? baseline::fom_u(z_min[l], z_max[l], s.depth[j]) : 0.0, s.b[j]);
          float* out = texel(g) + lay.weights;
          for (int k = 0; k <= N; ++k) out[k] = float(a[k]);
          for (int k = 0; k < N; ++k) out[N + 1 + k] = float(sn[k]);
        });
        break;
      default: unplanned(p);
    }
  }
};

}  // namespace

std::unique_ptr<TileWork> make_baseline_tiles(const MethodPlan& plan, const Settings& settings, VisibilityMap& map,
                                              TileWork* after) {
  switch (plan.method) {
    case Method::Occ: return std::make_unique<OccTiles>(plan, settings, map, after);
    case Method::Avsm: return std::make_unique<AvsmTiles>(plan, settings, map, after);
    case Method::Moments: return std::make_unique<MomentsTiles>(plan, settings, map, after);
    case Method::Fom: return std::make_unique<FomTiles>(plan, settings, map, after);
    default: break;
  }
  fail(Status::Internal, std::string(method_name(plan.method)) + " is not a baseline");
}

}  // namespace hs::cpu
