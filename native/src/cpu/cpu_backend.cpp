#include "cpu/cpu_backend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

#include <tbb/parallel_for.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "cpu/baseline_programs.h"
#include "cpu/dc_plus_program.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_program.h"
#include "cpu/tile_sweeps.h"
#include "cpu/triangle_raster.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

namespace hs::cpu {
namespace {

using texel::nearest_centre;  // named by the shared cluster-sum macros

[[noreturn]] void unplanned(const MethodPlan& plan, const PassPlan& p) {
  fail(Status::Internal, std::string("the CPU has no '") + p.name + "' pass for " + method_name(plan.method));
}

// Starts a map in the plan's layout, after its budget check.
void begin_map(const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  map.layers = plan.layout.layers;
  map.stride = plan.layout.stride;
  map.occ_bits = plan.layout.occ_bits;
  map.format = plan.layout.format;
  check_memory(plan.working_bytes(n_texels), budget, plan.budget_name);
  map.stats.bytes_per_texel = plan.bytes_per_texel;
}

// The stages of a build's tile phase, in the stats' order: "rasterize", then the plan's passes,
// then the caller's extra stage (the camera view's resolve) if any.
constexpr int kRasterStage = 0;
int stage_of(size_t pass) { return int(pass) + 1; }

// A method's passes over one tile: the base of each method's tile program. `after` runs once the
// map's texels of the tile are final (the camera view's resolve).
class MethodTiles : public TileWork {
 public:
  MethodTiles(const MethodPlan& method_plan, const Settings& settings, VisibilityMap& out, TileWork* after)
      : plan(method_plan), st(settings), lay(method_plan.layout), map(out), after_(after) {}

 protected:
  // Each fragment's texel in the map, per tile-local texel: the sweeps index by `local`.
  float* texel_row(TileContext& t, uint32_t local) const {
    return map.texels.data() + t.global(local) * size_t(lay.stride);
  }
  void finish(TileContext& t) {
    if (!after_) return;
    after_->run(t);
    t.lap(stage_of(plan.passes.size()));
  }
  const MethodPlan& plan;
  const Settings& st;
  const TexelLayout& lay;
  VisibilityMap& map;

 private:
  TileWork* after_;
};

// Pass 1 of dc, dc-fused and uniform: nearest and farthest fragment of a texel.
void depth_range(const TexelFragments& s, float& z_min, float& z_max) {
  float lo = kNoFragmentDepth, hi = -1.0f;
  for (uint32_t j = 0; j < s.n; ++j) lo = std::min(lo, s.depth[j]), hi = std::max(hi, s.depth[j]);
  z_min = lo, z_max = hi;
}

// ---------------------------------------------------------------------------------------------
// dc and dc-fused: density clustering (ALGORITHM.md passes 1-6). Each pass runs texel by texel
// over the texel's own fragments, with its sums in registers and local arrays.
class DcTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    // K as a constant where it is the default or 8, so that the loops over clusters unroll.
    const bool fused = plan.method == Method::DcFused;
    if (st.clusters == 4) fused ? run_k<4, true>(t) : run_k<4, false>(t);
    else if (st.clusters == 8) fused ? run_k<8, true>(t) : run_k<8, false>(t);
    else fused ? run_k<0, true>(t) : run_k<0, false>(t);
  }

 private:
  template <int KC, bool fused>
  void run_k(TileContext& t) {
    const int K = KC ? KC : st.clusters;
    // Tile-local per-texel state: z_min, z_max, pass 2's sums W[K], M[K] (fused: Q[K]) and
    // pass 3's W'[K], S[K]; the means mu[K] and the bins L[K], R[K]. See
    // HS_ADD_TO_CLUSTER_MEANS / _MOMENTS / _SPREAD (texel_math_shared.h).
    const int acc = fused ? 3 : 2;
    const size_t T = kTileTexels;
    float* const z_min = t.texel_state(T * size_t(2 + acc * K + 3 * K));
    float* const z_max = z_min + T;
    float* const sums = z_max + T;
    float* const mu = sums + T * size_t(acc * K);
    float* const bounds = mu + T * size_t(K);  // L[K], R[K] per texel
    uint8_t n_clusters[kTileTexels] = {};
    // The sweeps vectorized across texels (cpu/tile_sweeps.h), or the scalar loops below: the
    // same sums to the bit.
    const bool simd = sweeps::enabled();
    // K = 4 and 8: the per-texel steps (centres, means, spreads, bins) in the sweeps' registers
    // (sweeps::dc_means ...), their state k-major; the map's bins and weights written at the end.
    const bool fused_steps = simd && KC != 0 && sweeps::dc_kernels(K);
    // The sweeps' lanes hold texels by fragment count (fewer idle lanes): all of the state above
    // is then in slot order, l = runs.slot(local) for texel local (l = local in the scalar
    // loops); the map is written at the texel's place.
    const TexelRuns runs = simd ? t.runs(true) : TexelRuns{};
    float* const L_k = bounds;  // k-major: L[K] and R[K] in bounds' place, the weights B[K] in sums'
    float* const R_k = L_k + T * size_t(K);
    float* const B_k = sums;
    int32_t n_k[kTileTexels];
    const auto bins_out = [&](uint32_t l, size_t g, int n) {  // slot l's L and R, in the map too
      float* tx = map.texels.data() + g * size_t(lay.stride);
      const float* b = bounds + size_t(l) * size_t(2 * K);
      for (int k = 0; k < n; ++k) tx[lay.left + k] = b[k], tx[lay.right + k] = b[K + k];
    };
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      const PassPlan& p = plan.passes[i];
      switch (p.id) {
        case PassId::DepthRange:
          if (simd) sweeps::depth_range(runs, z_min, z_max);
          else t.by_texel([&](uint32_t l, size_t, const TexelFragments& s) { depth_range(s, z_min[l], z_max[l]); });
          break;
        case PassId::ClusterMeans:
        case PassId::ClusterMeansSpread:
          // One k-means step from uniform centres.
          if (fused_steps) {
            if (fused) sweeps::dc_fused_bins(runs, K, st.init_scale, z_min, z_max, mu, n_k, L_k, R_k);
            else sweeps::dc_means(runs, K, st.init_scale, z_min, z_max, mu, n_k);
            break;
          }
          if (simd) {  // the centres in mu's place until the means replace them
            for (int l = 0; l < kTileTexels; ++l)
              for (int k = 0; k < K && z_max[l] >= z_min[l]; ++k)  // only a texel with fragments uses its own
                mu[size_t(l) * size_t(K) + size_t(k)] = texel::initial_centre(k, K, z_min[l], z_max[l], st.init_scale);
            sweeps::nearest_sums(runs, fused ? ClusterSums::Moments : ClusterSums::Means, K, mu, K, nullptr, sums);
            break;
          }
          t.by_texel([&](uint32_t l, size_t, const TexelFragments& s) {
            float c[texel::kMaxK], W[texel::kMaxK] = {}, M[texel::kMaxK] = {}, Q[texel::kMaxK] = {};
            for (int k = 0; k < K; ++k) c[k] = texel::initial_centre(k, K, z_min[l], z_max[l], st.init_scale);
            for (uint32_t j = 0; j < s.n; ++j) {
              const float d = s.depth[j], b = s.b[j];
              if (fused) {
                HS_ADD_TO_CLUSTER_MOMENTS(c, K, d, b, W, M, Q);
              } else {
                HS_ADD_TO_CLUSTER_MEANS(c, K, d, b, W, M);
              }
            }
            float* out = sums + size_t(l) * size_t(acc * K);
            std::copy(W, W + K, out);
            std::copy(M, M + K, out + K);
            if (fused) std::copy(Q, Q + K, out + 2 * K);
          });
          break;
        case PassId::BinsFused:
          if (fused_steps) break;  // in the sweep before
          t.texels([&](uint32_t local, size_t g) {
            const uint32_t l = runs.slot(local);
            if (!(z_max[l] >= z_min[l])) return n_clusters[l] = 0, void();  // no fragment: no cluster
            const float* s = sums + size_t(l) * size_t(3 * K);
            float m[texel::kMaxK], sigma[texel::kMaxK];
            const int n = texel::clusters_from_moments(s, s + K, s + 2 * K, K, z_min[l], z_max[l], st.init_scale, m,
                                                       sigma);
            float* b = bounds + size_t(l) * size_t(2 * K);
            if (n) texel::cluster_bins(m, sigma, n, z_min[l], z_max[l], b, b + K);
            bins_out(l, g, n);
            std::copy(m, m + n, mu + size_t(l) * size_t(K));
            n_clusters[l] = uint8_t(n);
          });
          break;
        case PassId::Means:
          if (fused_steps) break;  // in the sweep before
          t.texels([&](uint32_t local, size_t) {
            const uint32_t l = runs.slot(local);
            if (!(z_max[l] >= z_min[l])) return n_clusters[l] = 0, void();  // no fragment: no cluster
            const float* s = sums + size_t(l) * size_t(2 * K);
            n_clusters[l] = uint8_t(texel::cluster_means(s, s + K, K, mu + size_t(l) * size_t(K)));
          });
          break;
        case PassId::ClusterSpread:
          // Pass 3: spread about the nearest mean (HS_ADD_TO_CLUSTER_SPREAD): W'[K], S[K].
          if (fused_steps) {  // and the bins
            sweeps::dc_spread_bins(runs, K, z_min, z_max, mu, n_k, L_k, R_k);
            break;
          }
          if (simd) {
            sweeps::nearest_sums(runs, ClusterSums::Spread, K, mu, K, n_clusters, sums);
            break;
          }
          t.by_texel([&](uint32_t l, size_t, const TexelFragments& s) {
            float W[texel::kMaxK] = {}, S[texel::kMaxK] = {};
            const float* const m = mu + size_t(l) * size_t(K);
            const int n = n_clusters[l];
            for (uint32_t j = 0; j < s.n; ++j) {
              const float d = s.depth[j], b = s.b[j];
              HS_ADD_TO_CLUSTER_SPREAD(m, n, d, b, W, S);
            }
            float* out = sums + size_t(l) * size_t(2 * K);
            std::copy(W, W + K, out);
            std::copy(S, S + K, out + K);
          });
          break;
        case PassId::Bins:
          if (fused_steps) break;  // in the sweep before
          t.texels([&](uint32_t local, size_t g) {
            const uint32_t l = runs.slot(local);
            const int n = n_clusters[l];
            if (!n) return;
            const float* s = sums + size_t(l) * size_t(2 * K);
            float sigma[texel::kMaxK];
            texel::cluster_spreads(s, s + K, n, sigma);
            float* b = bounds + size_t(l) * size_t(2 * K);
            texel::cluster_bins(mu + size_t(l) * size_t(K), sigma, n, z_min[l], z_max[l], b, b + K);
            bins_out(l, g, n);
          });
          break;
        case PassId::Histogram:
          // Pass 5: histogram into the bins.
          if (fused_steps) {  // then each texel's bins and weights into the map
            sweeps::dc_histogram(runs, K, L_k, R_k, mu, n_k, B_k);
            t.texels([&](uint32_t local, size_t g) {
              const uint32_t l = runs.slot(local);
              const int n = n_k[l];
              if (!n) return;  // no cluster: the map's zeros
              float* tx = map.texels.data() + g * size_t(lay.stride);
              for (int k = 0; k < n; ++k) tx[lay.left + k] = L_k[k * T + l], tx[lay.right + k] = R_k[k * T + l];
              for (int k = 0; k < K; ++k) tx[lay.weights + k] = B_k[k * T + l];
            });
            break;
          }
          if (simd) {  // into sums' place (free after the bins), then the map
            sweeps::histogram(runs, K, bounds, mu, n_clusters, sums);
            t.texels([&](uint32_t local, size_t g) {
              const uint32_t l = runs.slot(local);
              if (!n_clusters[l]) return;  // no fragment: the map's zeros
              const float* B = sums + size_t(l) * size_t(K);
              std::copy(B, B + K, map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights));
            });
            break;
          }
          t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
            float B[texel::kMaxK] = {};
            const float* bl = bounds + size_t(l) * size_t(2 * K);
            const float* m = mu + size_t(l) * size_t(K);
            const int n = n_clusters[l];
            for (uint32_t j = 0; j < s.n; ++j) B[texel::histogram_bin(bl, bl + K, m, n, s.depth[j])] += s.b[j];
            std::copy(B, B + K, map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights));
          });
          break;
        default: unplanned(plan, p);
      }
      t.lap(stage_of(i));
    }
    finish(t);
  }
};

// ---------------------------------------------------------------------------------------------
class UniformTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    const int N = lay.layers;
    float* const z_min = t.texel_state(size_t(2 + N) * kTileTexels);
    float* const z_max = z_min + kTileTexels;
    float* const bins = z_max + kTileTexels;  // N per texel: the vectorized histogram's
    const bool simd = sweeps::enabled();      // cpu/tile_sweeps.h, or the scalar loops
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      const PassPlan& p = plan.passes[i];
      switch (p.id) {
        case PassId::DepthRange:
          if (simd) {
            sweeps::depth_range(t.runs(), z_min, z_max);
            t.texels([&](uint32_t l, size_t g) {
              float* tx = map.texels.data() + g * size_t(lay.stride);
              tx[lay.z_min] = z_min[l], tx[lay.z_max] = z_max[l];
            });
            break;
          }
          t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
            depth_range(s, z_min[l], z_max[l]);
            float* tx = map.texels.data() + g * size_t(lay.stride);
            tx[lay.z_min] = z_min[l], tx[lay.z_max] = z_max[l];
          });
          break;
        case PassId::UniformHistogram:
          if (simd) {  // from 0, as the map's own weights would be; texels without fragments keep the map's zeros
            const TexelRuns runs = t.runs();
            sweeps::uniform_histogram(runs, N, z_min, z_max, bins);
            t.texels([&](uint32_t l, size_t g) {
              if (runs.begin[l + 1] == runs.begin[l]) return;
              const float* B = bins + size_t(l) * size_t(N);
              std::copy(B, B + N, map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights));
            });
            break;
          }
          t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
            float* B = map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights);
            for (uint32_t j = 0; j < s.n; ++j) B[texel::uniform_bin(z_min[l], z_max[l], N, s.depth[j])] += s.b[j];
          });
          break;
        default: unplanned(plan, p);
      }
      t.lap(stage_of(i));
    }
    finish(t);
  }
};

class OsmTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    const int N = lay.layers;
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      const PassPlan& p = plan.passes[i];
      switch (p.id) {
        case PassId::Slices:
          // One pass that bins each fragment into its slice (Sintorn & Assarsson's single-pass
          // form); the original renders the hair once per slice. One pass: no grouping by texel.
          t.sweep([&](const TileFragment& f) {
            texel_row(t, f.local)[lay.weights + texel::uniform_bin(0.0f, 1.0f, N, f.depth)] += f.b;
          });
          break;
        default: unplanned(plan, p);
      }
      t.lap(stage_of(i));
    }
    finish(t);
  }
};

class DomTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    const int K = lay.layers;
    float* const z0 = t.texel_state(size_t(2 + K) * kTileTexels);
    float* const z_back = z0 + kTileTexels;     // the vectorized front depth's by-product
    float* const layers = z_back + kTileTexels;  // K per texel
    const bool simd = sweeps::enabled();         // cpu/tile_sweeps.h, or the scalar loops
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      const PassPlan& p = plan.passes[i];
      switch (p.id) {
        case PassId::FrontDepth:
          if (simd) {  // z0 = min(kNoFragmentDepth, d...): depth_range's z_min
            sweeps::depth_range(t.runs(), z0, z_back);
            t.texels([&](uint32_t l, size_t g) { map.texels[g * size_t(lay.stride) + size_t(lay.z_front)] = z0[l]; });
            break;
          }
          t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
            float z = kNoFragmentDepth;
            for (uint32_t j = 0; j < s.n; ++j) z = std::min(z, s.depth[j]);
            z0[l] = z;
            map.texels[g * size_t(lay.stride) + size_t(lay.z_front)] = z;
          });
          break;
        case PassId::Layers:
          // The map's layer ends, computed once (the device gets the same: PassParams::dom_layer_end).
          if (simd) {  // from 0, as the map's own weights would be
            const TexelRuns runs = t.runs();
            sweeps::dom_layers(runs, K, z0, map.dom_layer_end, layers);
            t.texels([&](uint32_t l, size_t g) {
              if (runs.begin[l + 1] == runs.begin[l]) return;  // no fragment: the map's zeros
              const float* B = layers + size_t(l) * size_t(K);
              std::copy(B, B + K, map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights));
            });
            break;
          }
          t.by_texel([&](uint32_t l, size_t g, const TexelFragments& s) {
            float* B = map.texels.data() + g * size_t(lay.stride) + size_t(lay.weights);
            for (uint32_t j = 0; j < s.n; ++j) B[texel::dom_layer(z0[l], s.depth[j], K, map.dom_layer_end)] += s.b[j];
          });
          break;
        default: unplanned(plan, p);
      }
      t.lap(stage_of(i));
    }
    finish(t);
  }
};

class DepthTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    for (size_t i = 0; i < plan.passes.size(); ++i) {
      const PassPlan& p = plan.passes[i];
      switch (p.id) {
        case PassId::Depth: {
          // One pass: a sweep in raster order, no grouping by texel, into a tile-local copy
          // without branches (whether a fragment is in the core is close to a coin toss).
          float z[kTileTexels];
          std::fill(z, z + kTileTexels, kNoFragmentDepth);
          const TileFragments& F = t.fragments();
          for (size_t j = 0; j < F.count; ++j) {
            const uint32_t l = F.texel[j] & TileFragments::kTexelMask;
            // std::min(z, d) for core fragments; the others' d is replaced by +inf, which no
            // z (at most kNoFragmentDepth) exceeds. Bit masks: the compiler branched on a ?:.
            const uint32_t core = 0u - uint32_t((F.texel[j] & TileFragments::kCoreBit) != 0);
            uint32_t bits;
            std::memcpy(&bits, F.depth + j, sizeof bits);
            bits = (bits & core) | (0x7f800000u & ~core);
            float d;
            std::memcpy(&d, &bits, sizeof d);
            z[l] = d < z[l] ? d : z[l];
          }
          t.texels([&](uint32_t l, size_t g) { map.texels[g * size_t(lay.stride) + size_t(lay.z_min)] = z[l]; });
          break;
        }
        default: unplanned(plan, p);
      }
      t.lap(stage_of(i));
    }
    finish(t);
  }
};

// exact needs every texel's count before any texel's list can be placed: two tile phases, the
// first counting, the second filling and sorting (two rasterizations in all).
class ExactCountTiles final : public MethodTiles {
 public:
  ExactCountTiles(const MethodPlan& method_plan, const Settings& settings, VisibilityMap& out,
                  std::vector<uint32_t>& count)
      : MethodTiles(method_plan, settings, out, nullptr), count_(count) {}
  void run(TileContext& t) override {
    const size_t i = index_of(plan, PassId::ExactCount);
    uint32_t n[kTileTexels] = {};
    t.sweep([&](const TileFragment& f) { ++n[f.local]; });
    t.texels([&](uint32_t l, size_t g) { count_[g] = n[l]; });
    t.lap(stage_of(i));
  }
  static size_t index_of(const MethodPlan& plan, PassId id) {
    for (size_t i = 0; i < plan.passes.size(); ++i)
      if (plan.passes[i].id == id) return i;
    unplanned(plan, plan.pass(id));
  }

 private:
  std::vector<uint32_t>& count_;
};

class ExactFillTiles final : public MethodTiles {
 public:
  using MethodTiles::MethodTiles;
  void run(TileContext& t) override {
    // Fill: each texel's fragments, grouped in their order, into its list.
    t.by_texel([&](uint32_t, size_t g, const TexelFragments& s) {
      const uint32_t begin = map.exact_offsets[g];
      std::copy(s.depth, s.depth + s.n, map.exact_depth.data() + begin);
      std::copy(s.b, s.b + s.n, map.exact_optical_depth.data() + begin);
    });
    t.lap(stage_of(ExactCountTiles::index_of(plan, PassId::ExactFill)));
    // Sort: by depth, then T after each fragment as a prefix sum in double (the reference).
    std::vector<std::pair<float, float>>& frags = sort_buffer_.local();
    t.texels([&](uint32_t, size_t g) {
      const uint32_t begin = map.exact_offsets[g], end = map.exact_offsets[g + 1];
      if (end - begin < 1) return;
      frags.resize(end - begin);
      for (uint32_t j = begin; j < end; ++j) frags[j - begin] = {map.exact_depth[j], map.exact_optical_depth[j]};
      std::sort(frags.begin(), frags.end());
      double T = 0.0;
      for (uint32_t j = begin; j < end; ++j) {
        T += frags[j - begin].second;
        map.exact_depth[j] = frags[j - begin].first;
        map.exact_optical_depth[j] = float(T);
      }
    });
    t.lap(stage_of(ExactCountTiles::index_of(plan, PassId::ExactSort)));
    finish(t);
  }

 private:
  tbb::enumerable_thread_specific<std::vector<std::pair<float, float>>> sort_buffer_;
};

std::vector<std::string> stage_names(const MethodPlan& plan, const char* after_name) {
  std::vector<std::string> names = {"rasterize"};
  for (const PassPlan& p : plan.passes) names.push_back(p.name);
  if (after_name) names.push_back(after_name);
  return names;
}
std::vector<bool> geometry_stages(const MethodPlan& plan) {
  std::vector<bool> g = {false};
  for (const PassPlan& p : plan.passes) g.push_back(p.kind == PassKind::Geometry);
  return g;
}

}  // namespace

void mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias, LargeVector<float>& out) {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  for (const Mesh* m : meshes) {
    const uint32_t base = uint32_t(positions.size());
    positions.insert(positions.end(), m->positions.begin(), m->positions.end());
    for (uint32_t i : m->indices) indices.push_back(base + i);
  }
  const RasterProjection proj = view.raster_projection();
  out.resize(size_t(proj.width) * size_t(proj.height));
  rasterize_triangle_depth(positions, indices, proj, light_mesh_clip_z(proj.far_z), bias, kNoOccluderDepth, out.data());
}

void run_method_tiles(const SegmentRaster& raster, Method method, const Settings& st, uint64_t budget,
                      const std::atomic<bool>* cancel, TileScratch& scratch, VisibilityMap& map, const TileAfter& after) {
  const size_t n_texels = size_t(raster.width()) * size_t(raster.height());
  const MethodPlan plan = method_plan(method, st);
  begin_map(plan, n_texels, budget, map);
  StageTimes times(stage_names(plan, after.work ? after.name : nullptr));
  std::vector<bool> geometry = geometry_stages(plan);
  map.stats.geometry_passes += int(plan.geometry_passes());

  // The map, allocated before the tiles: each tile task writes its own texels of it.
  auto t0 = Clock::now();
  const TexelLayout& lay = plan.layout;
  if (method == Method::Dom) map.set_dom_exponent(st.dom_exponent);
  // The lookup's settings (here, so the camera view's eye-space maps get them too).
  if (method == Method::Moments) map.moment_bias = st.moment_bias, map.moment_overestimation = st.moment_overestimation;
  if (method != Method::Exact)
    map.texels.assign(n_texels * size_t(lay.stride), method == Method::Depth ? kNoFragmentDepth : 0.0f);
  double allocate_ms = ms_since(t0);
  const uint64_t working = plan.working_bytes(n_texels);
  const uint64_t buffer_budget = budget > working ? budget - working : 0;

  double tiles_ms = 0.0;
  bool first = true;
  const auto phase = [&](TileWork& work) {
    const auto t1 = Clock::now();
    const TilePhaseResult r = run_tiles(raster, scratch, after.wide, buffer_budget, cancel, times, kRasterStage, work);
    tiles_ms += ms_since(t1);
    if (first) map.stats.fragments = r.fragments, map.stats.fallback_tiles = r.fallback_tiles;
    first = false;
    ++map.stats.rasterizations;
  };
  switch (method) {
    case Method::Dc:
    case Method::DcFused: {
      DcTiles w(plan, st, map, after.work);
      phase(w);
      break;
    }
    case Method::Uniform: {
      UniformTiles w(plan, st, map, after.work);
      phase(w);
      break;
    }
    case Method::Osm: {
      OsmTiles w(plan, st, map, after.work);
      phase(w);
      break;
    }
    case Method::Dom: {
      DomTiles w(plan, st, map, after.work);
      phase(w);
      break;
    }
    case Method::Depth: {
      DepthTiles w(plan, st, map, after.work);
      phase(w);
      break;
    }
    case Method::Occ:
    case Method::Avsm:
    case Method::Moments:
    case Method::Fom: phase(*make_baseline_tiles(plan, st, map, after.work)); break;
    case Method::DcPlus: phase(*dc_plus_tiles(plan, st, map, after.work)); break;
    case Method::Exact: {
      std::vector<uint32_t> count(n_texels, 0);
      ExactCountTiles counting(plan, st, map, count);
      phase(counting);
      t0 = Clock::now();
      const uint64_t total = std::accumulate(count.begin(), count.end(), uint64_t(0));
      check_memory(exact_fragment_bytes(n_texels, total), budget, kExactFragmentsBudgetName);
      if (total >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "exact reference: more than 2^32 fragments");
      map.exact_offsets.assign(n_texels + 1, 0);
      for (size_t i = 0; i < n_texels; ++i) map.exact_offsets[i + 1] = map.exact_offsets[i] + count[i];
      map.exact_depth.assign(size_t(total), 0.0f);
      map.exact_optical_depth.assign(size_t(total), 0.0f);
      map.stats.bytes_per_texel = exact_bytes_per_texel(n_texels, total);
      allocate_ms += ms_since(t0);
      ExactFillTiles filling(plan, st, map, after.work);
      phase(filling);
      break;
    }
  }
  if (after.work) geometry.push_back(false);
  map.stats.passes.push_back({"allocate", allocate_ms, false});
  times.report(tiles_ms, geometry, map.stats);
  map.stats.scratch_bytes = scratch.memory_bytes();
}

// ---------------------------------------------------------------------------------------------
// Kept light setups. A setup's inputs are recorded as bytes (the sizes, then the data, in one fixed
// order) in one reused block, and a later request matches only if its own bytes are the same: no
// hash, so no collision can hand a build another light's lists.
namespace {

// Calls f(data, bytes) for each input of a light's setup: the hair as the view fit and the
// projection read it, the fit points, the light, the resolution and the settings the raster uses.
template <class F>
void setup_inputs(const BuildRequest& req, const PreparedRequest& prepared, F&& f) {
  const auto value = [&](const auto& v) { f(&v, sizeof v); };
  const auto array = [&](const auto& v) {
    const uint64_t n = v.size();
    value(n);
    if (n) f(v.data(), n * sizeof(v[0]));
  };
  // The small inputs first: another light's setup differs there, before its hair is compared.
  const Light& l = req.light;
  value(l.type), value(l.position), value(l.direction), value(l.shadow_resolution), value(l.kernel_width);
  value(prepared.resolution), value(prepared.memory_limit);
  value(prepared.settings.kernel_width), value(prepared.settings.opacity_scale);
  array(req.fit_points);
  value(uint64_t(req.hair.size()));
  for (const Strands* s : req.hair) array(s->points), array(s->offsets), array(s->radius), array(s->opacity);
}

// The inputs of the meshes' opaque depth: the meshes, the view's projection and the bias.
template <class F>
void mesh_inputs(const std::vector<const Mesh*>& meshes, const RasterProjection& p, float bias, F&& f) {
  const auto value = [&](const auto& v) { f(&v, sizeof v); };
  value(uint64_t(meshes.size()));
  for (const Mesh* m : meshes) {
    value(uint64_t(m->positions.size())), value(uint64_t(m->indices.size()));
    if (!m->positions.empty()) f(m->positions.data(), m->positions.size() * sizeof(glm::vec3));
    if (!m->indices.empty()) f(m->indices.data(), m->indices.size() * sizeof(uint32_t));
  }
  value(p.world_to_view), value(uint32_t(p.perspective)), value(p.scale_x), value(p.scale_y), value(p.offset_x);
  value(p.offset_y), value(p.near_z), value(p.far_z), value(p.width), value(p.height), value(uint32_t(p.flip_y));
  value(bias);
}

using Bytes = LargeVector<unsigned char>;

template <class Walk>
void record(Bytes& out, Walk&& walk) {
  size_t n = 0;
  walk([&](const void*, size_t bytes) { n += bytes; });
  out.resize(n);
  size_t at = 0;
  walk([&](const void* p, size_t bytes) { std::memcpy(out.data() + at, p, bytes), at += bytes; });
}
template <class Walk>
bool same(const Bytes& kept, Walk&& walk) {
  size_t at = 0;
  bool equal = true;
  walk([&](const void* p, size_t bytes) {
    if (!equal) return;
    equal = at + bytes <= kept.size() && std::memcmp(kept.data() + at, p, bytes) == 0;
    at += bytes;
  });
  return equal && at == kept.size();
}

}  // namespace

class KeptLightSetups {
 public:
  // At most this many of each (two lights, each with a coarse and a full resolution), and in all
  // at most half the memory limit of the build that keeps one; the least recently used go first.
  static constexpr size_t kMaxEntries = 4;
  struct Setup {
    Bytes inputs;
    LightView view;
    std::unique_ptr<SegmentRaster> raster;
    mutable uint64_t used = 0;
    uint64_t bytes() const { return inputs.size() + raster->memory_bytes(); }
  };
  struct MeshDepth {
    Bytes inputs;
    LargeVector<float> depth;
    uint64_t used = 0;
    uint64_t bytes() const { return inputs.size() + depth.size() * sizeof(float); }
  };

  // Shared: a build holds its setup even if a later keep() drops it from the list.
  std::shared_ptr<const Setup> find(const BuildRequest& req, const PreparedRequest& prepared) {
    for (const std::shared_ptr<Setup>& s : setups_)
      if (same(s->inputs, [&](auto&& f) { setup_inputs(req, prepared, f); })) return s->used = ++clock_, s;
    return nullptr;
  }
  MeshDepth* find(const std::vector<const Mesh*>& meshes, const RasterProjection& proj, float bias) {
    for (MeshDepth& m : meshes_)
      if (same(m.inputs, [&](auto&& f) { mesh_inputs(meshes, proj, bias, f); })) return m.used = ++clock_, &m;
    return nullptr;
  }
  void keep(const BuildRequest& req, const PreparedRequest& prepared, const LightView& view,
            std::unique_ptr<SegmentRaster> raster) {
    auto s = std::make_shared<Setup>();
    record(s->inputs, [&](auto&& f) { setup_inputs(req, prepared, f); });
    s->view = view, s->raster = std::move(raster), s->used = ++clock_;
    setups_.push_back(std::move(s));
    trim(prepared.memory_limit / 2);
  }
  // The kept copy (null if the bound dropped it at once), valid until the next change to the list.
  const MeshDepth* keep(const std::vector<const Mesh*>& meshes, const RasterProjection& proj, float bias,
                        const LargeVector<float>& depth, uint64_t memory_limit) {
    MeshDepth m;
    record(m.inputs, [&](auto&& f) { mesh_inputs(meshes, proj, bias, f); });
    m.depth = depth, m.used = clock_ + 1;
    meshes_.push_back(std::move(m));
    const uint64_t newest = ++clock_;
    trim(memory_limit / 2);
    const auto it = std::find_if(meshes_.begin(), meshes_.end(), [&](const MeshDepth& k) { return k.used == newest; });
    return it == meshes_.end() ? nullptr : &*it;
  }
  uint64_t bytes() const {
    uint64_t n = 0;
    for (const std::shared_ptr<Setup>& s : setups_) n += s->bytes();
    for (const MeshDepth& m : meshes_) n += m.bytes();
    return n;
  }
  // What is held besides the setup and the mesh depth a build runs on (which it counts as its own).
  uint64_t bytes_besides(const Setup* setup, const MeshDepth* depth) const {
    uint64_t n = 0;
    for (const std::shared_ptr<Setup>& s : setups_) n += s.get() == setup ? 0 : s->bytes();
    for (const MeshDepth& m : meshes_) n += &m == depth ? 0 : m.bytes();
    return n;
  }
  void clear() { setups_.clear(), meshes_.clear(); }

 private:
  // Drops the least recently used until each list holds at most kMaxEntries and all together at
  // most `limit` bytes.
  void trim(uint64_t limit) {
    for (;;) {
      const bool over = bytes() > limit;
      if (!over && setups_.size() <= kMaxEntries && meshes_.size() <= kMaxEntries) return;
      const auto oldest = [](auto& list) {
        return std::min_element(list.begin(), list.end(), [](const auto& a, const auto& b) { return used(a) < used(b); });
      };
      const bool drop_setup =
          !setups_.empty() && (setups_.size() > kMaxEntries ||
                               (over && (meshes_.empty() || used(*oldest(setups_)) < used(*oldest(meshes_)))));
      if (drop_setup) setups_.erase(oldest(setups_));
      else if (!meshes_.empty()) meshes_.erase(oldest(meshes_));
      else return;
    }
  }
  static uint64_t used(const std::shared_ptr<Setup>& s) { return s->used; }
  static uint64_t used(const MeshDepth& m) { return m.used; }
  std::vector<std::shared_ptr<Setup>> setups_;
  std::vector<MeshDepth> meshes_;
  uint64_t clock_ = 0;
};

void KeptLightSetupsDeleter::operator()(KeptLightSetups* kept) const { delete kept; }
void CpuBackend::forget_kept() { kept_ = make_kept_light_setups(); }
KeptLightSetupsPtr make_kept_light_setups() { return KeptLightSetupsPtr(new KeptLightSetups); }
uint64_t kept_bytes(const KeptLightSetups& kept) { return kept.bytes(); }

namespace {

// One build whose buffers, with what `kept` holds for other builds, stay within memory_limit_mb.
VisibilityMap build_within_limit(const BuildRequest& req, TileScratch* scratch, KeptLightSetups* kept,
                                 uint64_t held_beside) {
  const auto t_build = Clock::now();
  const PreparedRequest prepared = prepare_request(req);
  const Settings& st = prepared.settings;
  const int res = prepared.resolution;
  const uint64_t limit = prepared.memory_limit;

  VisibilityMap map = start_map(req, prepared, "cpu");
  std::unique_ptr<TileScratch> own_scratch;
  if (!scratch) own_scratch = std::make_unique<TileScratch>(), scratch = own_scratch.get();

  // The limit less what the kept state holds for other builds (it is trimmed to half the limit,
  // and build_visibility drops it all where a build does not fit beside it).
  const KeptLightSetups::Setup* setup_in_use = nullptr;
  const KeptLightSetups::MeshDepth* depth_in_use = nullptr;
  const auto left = [&] {
    const uint64_t held = held_beside + (kept ? kept->bytes_besides(setup_in_use, depth_in_use) : 0);
    return limit > held ? limit - held : 0;
  };

  tbb::task_arena arena(st.threads > 0 ? st.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    const auto t0 = Clock::now();
    const std::shared_ptr<const KeptLightSetups::Setup> found = kept ? kept->find(req, prepared) : nullptr;
    std::unique_ptr<SegmentRaster> fresh;
    if (found) {
      map.view = found->view;
    } else {
      map.view = fit_light_view(req, res);
      fresh = std::make_unique<SegmentRaster>(req.hair, map.view, st, left());
    }
    SegmentRaster& raster = found ? *found->raster : *fresh;
    setup_in_use = found.get();
    map.stats.passes.push_back({found ? "setup (kept)" : "setup", ms_since(t0), false});
    if (!req.meshes.empty()) {
      // Opaque casters first: their depth (plus mesh_bias, against self-shadowing) ends every
      // texel's visibility function, and hair behind it is dropped before any method sees it.
      const auto t1 = Clock::now();
      check_memory(uint64_t(res) * uint64_t(res) * 8, left(), "mesh depth");
      const RasterProjection proj = map.view.raster_projection();
      const KeptLightSetups::MeshDepth* const depth = kept ? kept->find(req.meshes, proj, st.mesh_bias) : nullptr;
      if (depth) {
        map.opaque_depth = depth->depth;
        depth_in_use = depth;
      } else {
        mesh_depth(req.meshes, map.view, st.mesh_bias, map.opaque_depth);
        if (kept) depth_in_use = kept->keep(req.meshes, proj, st.mesh_bias, map.opaque_depth, limit);
      }
      map.stats.passes.push_back({depth ? "mesh depth (kept)" : "mesh depth", ms_since(t1), false});
    }
    // The raster reads the map's opaque depth during this build only (a kept raster outlives it).
    struct Unset {
      SegmentRaster& r;
      ~Unset() { r.set_opaque_depth(nullptr); }
    } unset{raster};
    raster.set_opaque_depth(map.opaque_depth.empty() ? nullptr : map.opaque_depth.data());
    const uint64_t room = left();
    const uint64_t budget = room > raster.memory_bytes() ? room - raster.memory_bytes() : 0;
    run_method_tiles(raster, req.method, st, budget, req.cancel, *scratch, map);
    if (fresh && kept) kept->keep(req, prepared, map.view, std::move(fresh));
    if (kept) map.stats.scratch_bytes += kept->bytes();
    map.stats.peak_bytes = raster.memory_bytes() + map.texels.size() * 4 + map.exact_depth.size() * 8 +
                           map.exact_offsets.size() * 4 + map.opaque_depth.size() * 4 + map.stats.scratch_bytes;
  });
  for (const PassTiming& p : map.stats.passes) map.stats.build_ms += p.ms;
  map.stats.wall_ms = ms_since(t_build);
  return map;
}

}  // namespace

VisibilityMap build_visibility(const BuildRequest& req, TileScratch* scratch, KeptLightSetups* kept,
                               uint64_t held_beside) {
  if (!kept || kept->bytes() == 0) return build_within_limit(req, scratch, kept, held_beside);
  try {
    return build_within_limit(req, scratch, kept, held_beside);
  } catch (const OverMemoryLimit&) {
    // Over the limit beside what is kept: the build comes first, and runs again without it.
    kept->clear();
    return build_within_limit(req, scratch, kept, held_beside);
  }
}

}  // namespace hs::cpu

namespace hs::cpu {

CpuBackend::CpuBackend()
    : kept_(make_kept_light_setups()), scratch_(std::make_unique<TileScratch>()), camera_(make_camera_view_state()) {}
CpuBackend::~CpuBackend() = default;
VisibilityMap CpuBackend::build_visibility(const BuildRequest& request) {
  KeptLightSetups* const kept = frames_open_ > 0 ? kept_.get() : nullptr;
  const uint64_t camera_bytes = camera_view_state_bytes(*camera_);
  if (camera_bytes == 0) return cpu::build_visibility(request, scratch_.get(), kept);
  try {
    return cpu::build_visibility(request, scratch_.get(), kept, camera_bytes);
  } catch (const OverMemoryLimit&) {
    // Over the limit beside the camera view's buffers too: they go (the next frame allocates them
    // again), so the build fails only where one with nothing kept would.
    camera_ = make_camera_view_state();
    return cpu::build_visibility(request, scratch_.get(), kept);
  }
}
void CpuBackend::camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) {
  // The camera view's buffers stay within the limit less the light setups kept beside them; where
  // they do not fit, the kept setups go (as for a light build) and it runs with the whole limit.
  const uint64_t held = kept_bytes(*kept_);
  if (held == 0) return cpu::camera_view(frame, cancel, out, scratch_.get(), CameraResolve::Fast, camera_.get());
  CameraFrame within = frame;
  within.memory_limit = frame.memory_limit > held ? frame.memory_limit - held : 0;
  try {
    cpu::camera_view(within, cancel, out, scratch_.get(), CameraResolve::Fast, camera_.get());
  } catch (const OverMemoryLimit&) {
    forget_kept();
    out.timings.clear();  // the failed run's stages
    cpu::camera_view(frame, cancel, out, scratch_.get(), CameraResolve::Fast, camera_.get());
  }
}

}  // namespace hs::cpu
