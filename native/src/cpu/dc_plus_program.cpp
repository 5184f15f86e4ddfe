#include "cpu/dc_plus_program.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "core/error.h"
#include "cpu/tile_sweeps.h"
#include "shadow/texel_math.h"

namespace hs::cpu {
namespace {

using texel::nearest_centre;  // named by HS_ADD_TO_CLUSTER_MOMENTS

class DcPlusTiles final : public TileWork {
 public:
  DcPlusTiles(const MethodPlan& plan, const Settings& st, VisibilityMap& map, TileWork* after)
      : plan_(plan), st_(st), map_(map), after_(after) {}

  void run(TileContext& t) override {
    // K as a constant for the default, so the loops over clusters unroll.
    if (st_.dcplus_clusters == 8) run_k<8>(t);
    else run_k<0>(t);
  }

 private:
  template <int KC>
  void run_k(TileContext& t) {
    const int K = KC ? KC : st_.dcplus_clusters;
    const int N = st_.dcplus_init == 1 ? st_.dcplus_init_slices : 0;
    const uint32_t format = plan_.layout.format;
    const bool occupancy = (format & HS_DCPLUS_OCCUPANCY) != 0;
    const bool front_cells = (format & HS_DCPLUS_FRONT_CELLS) != 0;
    const int lloyd_steps = st_.dcplus_lloyd_steps;
    // Tile-local per-texel state: z_min, z_max, max b; the quantile histogram (N: by texel in the
    // scalar loops, slice-major in the vectorized sweeps'); the clusters
    // mu[K], sigma[K], W[K] (before the first Lloyd step mu holds the initial centres).
    const size_t T = kTileTexels;
    float* const z_min = t.texel_state(T * size_t(4 + N + 3 * K));
    float* const z_max = z_min + T;
    float* const b_max = z_max + T;
    float* const hist = b_max + T;
    float* const clusters = hist + T * size_t(N);
    // The vectorized sweeps' occupancy thresholds (cpu/tile_sweeps.h), whose Lloyd steps update
    // the clusters in place. Without them the scalar loops below run: the same sums to the bit.
    float* const bit_threshold = clusters + T * size_t(3 * K);
    const bool simd = sweeps::enabled();
    // The vectorized sweeps' lanes hold texels by fragment count (fewer idle lanes): all of the
    // state above is then in slot order, runs.slot(l) for texel l, and the pack's words go back to
    // texel order.
    const TexelRuns runs = simd ? t.runs(true) : TexelRuns{};
    uint8_t n_clusters[kTileTexels] = {};
    uint32_t bits[2 * kTileTexels] = {};
    const auto mu_of = [&](uint32_t l) { return clusters + size_t(l) * size_t(3 * K); };
    int lloyd_done = 0;
    for (size_t i = 0; i < plan_.passes.size(); ++i) {
      const PassPlan& p = plan_.passes[i];
      switch (p.id) {
        case PassId::DcPlusRange:
          if (simd) {
            sweeps::range_and_slices(runs, z_min, z_max, b_max, N, hist);
            break;
          }
          t.by_texel([&](uint32_t l, size_t, const TexelFragments& s) {
            float lo = kNoFragmentDepth, hi = -1.0f, top = 0.0f;
            float* h = hist + size_t(l) * size_t(N);
            std::fill(h, h + N, 0.0f);
            for (uint32_t j = 0; j < s.n; ++j) {
              const float d = s.depth[j], b = s.b[j];
              lo = std::min(lo, d), hi = std::max(hi, d), top = std::max(top, b);
              if (N) h[texel::uniform_bin(0.0f, 1.0f, N, d)] += b;
            }
            z_min[l] = lo, z_max[l] = hi, b_max[l] = top;
          });
          break;
        case PassId::DcPlusCentres:
          if (simd && N) {  // range_and_slices' slice-major histogram
            sweeps::quantile_centres(z_min, z_max, N, hist, K, clusters, n_clusters);
            break;
          }
          t.texels([&](uint32_t local, size_t) {
            const uint32_t l = runs.slot(local);
            float* c = mu_of(l);
            std::fill(c, c + 3 * K, 0.0f);
            if (!(z_max[l] >= z_min[l])) return;  // no fragment: no clusters
            if (N) {
              texel::quantile_centres(hist + size_t(l) * size_t(N), N, z_min[l], z_max[l], K, c);
            } else {
              for (int k = 0; k < K; ++k) c[k] = texel::initial_centre(k, K, z_min[l], z_max[l], 1.0f);
            }
            n_clusters[l] = uint8_t(K);
          });
          break;
        case PassId::DcPlusLloyd: {
          const bool last_step = ++lloyd_done == lloyd_steps;
          const bool set_bits = occupancy && last_step;
          if (simd) {  // the sums turned into the clusters as each vector of texels ends
            // The bits depend on z_min, z_max, b_max and the fragments only, not on the clusters:
            // set in the first step, which sums no Q unless it is also the last (the registers of
            // 16 sums, not 24, left for them). A step before the last needs no spreads: the next
            // one overwrites every slot it wrote but the zeros past its n (tile_sweeps.h).
            const bool first_bits = occupancy && lloyd_done == 1;
            if (first_bits)
              for (int l = 0; l < kTileTexels; ++l) bit_threshold[l] = texel::kDcPlusOccupancyRel * b_max[l];
            sweeps::lloyd_step(runs, K, clusters, n_clusters, z_min, z_max, bit_threshold,
                               first_bits ? bits : nullptr, front_cells, last_step);
            break;
          }
          t.by_texel([&](uint32_t l, size_t, const TexelFragments& s) {
            const int n = n_clusters[l];
            if (!n) return;
            float c[texel::kMaxK], W[texel::kMaxK] = {}, M[texel::kMaxK] = {}, Q[texel::kMaxK] = {};
            float* const mu = mu_of(l);
            std::copy(mu, mu + n, c);
            const float lo = z_min[l], hi = z_max[l], threshold = texel::kDcPlusOccupancyRel * b_max[l];
            uint32_t word[2] = {0, 0};
            for (uint32_t j = 0; j < s.n; ++j) {
              const float d = s.depth[j], b = s.b[j];
              HS_ADD_TO_CLUSTER_MOMENTS(c, n, d, b, W, M, Q);
              if (set_bits && b > threshold) {
                const int cell = front_cells ? texel::occupancy_front_cell(lo, hi, d) : texel::occupancy_cell(lo, hi, d);
                word[cell >> 5] |= 1u << (cell & 31);
              }
            }
            n_clusters[l] = uint8_t(texel::lloyd_update(W, M, Q, c, n, mu, mu + K, mu + 2 * K));
            if (set_bits) bits[2 * l] = word[0], bits[2 * l + 1] = word[1];
          });
          break;
        }
        case PassId::DcPlusHistogram:
          // The paper's ramp: bins from the means and spreads, the weights re-summed into them.
          t.by_texel([&](uint32_t local, size_t, const TexelFragments& s) {
            const uint32_t l = runs.slot(local);
            const int n = n_clusters[l];
            if (!n) return;
            float* const mu = mu_of(l);
            float L[texel::kMaxK], R[texel::kMaxK], B[texel::kMaxK] = {};
            texel::cluster_bins(mu, mu + K, n, z_min[l], z_max[l], L, R);
            for (uint32_t j = 0; j < s.n; ++j) B[texel::histogram_bin(L, R, mu, n, s.depth[j])] += s.b[j];
            std::copy(B, B + n, mu + 2 * K);
          });
          break;
        case PassId::DcPlusPack:
          if (simd && (format & HS_DCPLUS_Q16) != 0) {
            const size_t stride = size_t(plan_.layout.stride);
            if (stride != size_t(HS_DCPLUS_STRIDE(K, format)))  // dcplus_pack_q16 writes this layout
              fail(Status::Internal, "dc-plus: the plan's texel stride is not the q16 pack's");
            uint32_t words[kTileTexels * (3 * texel::kMaxK + 4)];
            sweeps::dcplus_pack_q16(z_min, z_max, clusters, bits, K, occupancy, words, runs.texel_of);
            // A row of texels at once: 16 copies of 64 bytes (K = 8 with bits) ran as rep movs,
            // whose start-up was most of this loop.
            t.texel_rows([&](uint32_t l, size_t g, size_t n) {
              std::memcpy(map_.texels.data() + g * stride, words + l * stride, sizeof(uint32_t) * stride * n);
            });
            break;
          }
          t.texels([&](uint32_t local, size_t g) {
            const uint32_t l = runs.slot(local);
            texel::DcPlusTexel c{};
            c.z_min = z_min[l], c.z_max = z_max[l];
            const float* const mu = mu_of(l);
            std::copy(mu, mu + K, c.mu);
            std::copy(mu + K, mu + 2 * K, c.sigma);
            std::copy(mu + 2 * K, mu + 3 * K, c.W);
            c.bits_lo = bits[2 * l], c.bits_hi = bits[2 * l + 1];
            uint32_t words[3 * texel::kMaxK + 4];
            texel::dcplus_pack(c, K, format, words);
            std::memcpy(map_.texels.data() + g * size_t(plan_.layout.stride), words,
                        sizeof(uint32_t) * size_t(plan_.layout.stride));
          });
          break;
        default:
          fail(Status::Internal, std::string("the CPU has no '") + p.name + "' pass for " + method_name(plan_.method));
      }
      t.lap(int(i) + 1);
    }
    if (after_) {
      after_->run(t);
      t.lap(int(plan_.passes.size()) + 1);
    }
  }

  const MethodPlan& plan_;
  const Settings& st_;
  VisibilityMap& map_;
  TileWork* after_;
};

}  // namespace

std::unique_ptr<TileWork> dc_plus_tiles(const MethodPlan& plan, const Settings& settings, VisibilityMap& map,
                                        TileWork* after) {
  return std::make_unique<DcPlusTiles>(plan, settings, map, after);
}

}  // namespace hs::cpu
