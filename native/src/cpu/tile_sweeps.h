// The per-fragment sweeps of the light methods, vectorized across texels: each lane of a vector
// owns one texel of the tile and walks that texel's own fragments (grouped by TileContext::by_texel),
// so every per-texel sum is accumulated in the same order, with the same operations, as the
// scalar loops in cpu_backend.cpp and dc_plus_program.cpp (the shared kernels of
// shaders/texel_math_shared.h, with the nearest centre and the bin chosen without branches). The
// maps are therefore the same to the bit (the tests compare every compiled target with the scalar
// loops). Written with Highway, dispatched at run time like the rasterizer (cpu/tile_raster_simd.h).
//
// Every function covers all kTileTexels texels of a tile. depth_range and range_and_slices give a
// texel without fragments the value of an empty loop (z_min = kNoFragmentDepth, z_max = -1); the
// sums and histograms of such a texel may be left as they were (callers skip empty texels),
// except the occupancy bits, which are zeroed.
#pragma once

#include <cstdint>

namespace hs::cpu {

// A tile's fragments by texel, in one of two layouts. Texel l has begin[l + 1] - begin[l]
// fragments, in raster order.
// - Grouped (lanes == 0): texel l's are [begin[l], begin[l + 1]) of depth and b; the sweeps
//   gather them.
// - Interleaved (lanes == sweeps::lanes()): the texels in vectors of `lanes`, fragment j of the
//   texel in lane i of vector v at (row[v] + j) * lanes + i of depth and b, so a sweep step loads
//   one vector; slots past a texel's count hold stale values, never used.
// - Interleaved by count (texel_of set, TileContext::runs(true)): lane slot s (vector s / lanes,
//   lane s % lanes) holds texel texel_of[s], the texels ordered by fragment count (ties in texel
//   order) so that a vector's lanes have similar counts; begin and every per-texel array the
//   sweeps read or write are then in slot order (entry s for texel texel_of[s]).
struct TexelRuns {
  const uint32_t* begin = nullptr;  // kTileTexels + 1 offsets
  const float* depth = nullptr;
  const float* b = nullptr;
  int lanes = 0;
  const uint32_t* row = nullptr;  // interleaved: kTileTexels / lanes first rows
  const uint8_t* texel_of = nullptr;  // by count: slot -> texel (nullptr: slot l is texel l)
  const uint8_t* slot_of = nullptr;   // by count: texel -> slot
  // Texel `local`'s entry in the per-texel arrays the sweeps read and write.
  uint32_t slot(uint32_t local) const { return slot_of ? uint32_t(slot_of[local]) : local; }
};

// The cluster sums of a nearest-centre sweep (texel_math_shared.h's macros).
enum class ClusterSums {
  Means,    // HS_ADD_TO_CLUSTER_MEANS: W, M = sum b d; 2 K floats per texel
  Moments,  // HS_ADD_TO_CLUSTER_MOMENTS: W, M = sum b r, Q = sum b r r; 3 K floats
  Spread,   // HS_ADD_TO_CLUSTER_SPREAD: W, S = sum b r r; 2 K floats
  Offsets,  // Moments without Q: W, M = sum b r; 2 K floats (a Lloyd step whose spreads no one reads)
};

namespace sweeps {

// False where only Highway's portable target runs (slower than the scalar loops) or when
// HS_SWEEPS=scalar is set (read once); the programs then run their scalar loops.
bool enabled();
void set_enabled(bool on);  // tests and benchmarks
// The lanes of the target the sweeps run now: the interleaved layout's width.
int lanes();

// z_min = min d and z_max = max d of each texel (depth_range in cpu_backend.cpp).
void depth_range(const TexelRuns& runs, float* z_min, float* z_max);

// Each fragment to the nearest of its texel's n[l] centres (ties to the lower index), summing
// `what` per cluster. centres: K of every `centre_stride` floats per texel; n: clusters per texel (nullptr: K for every texel);
// sums: per texel W[K], then M[K] (Means, Moments, Offsets) or S[K] (Spread), then Q[K] (Moments).
// K <= 8.
void nearest_sums(const TexelRuns& runs, ClusterSums what, int K, const float* centres, int centre_stride,
                  const uint8_t* n, float* sums);

// dc-plus's depth range: z_min, z_max, the largest b (std::max from 0) and, for N > 0 slices,
// hist[uniform_bin(0, 1, N, d) * kTileTexels + l] += b, slice-major so that quantile_centres loads
// a slice of a vector's texels at once. Written: for each vector of texels with fragments, at
// least the slices [j_lo, j_hi] that quantile_centres reads (uniform_bin(0, 1, N, z) of the lanes'
// z_min and z_max), 0 in the slices a lane's fragments miss; the other slices are left as they were.
void range_and_slices(const TexelRuns& runs, float* z_min, float* z_max, float* b_max, int N, float* hist);

// dc-plus's quantile centres (texel::quantile_centres, the uniform cells where a texel has no
// weight) from range_and_slices' z_min, z_max and slice-major hist (N > 0 slices): for every
// texel, clusters[3 K l + k] = c_k (k < K) and the K spreads and weights after them 0, all 0 and
// n[l] = 0 where the texel has no fragment, else n[l] = K.
void quantile_centres(const float* z_min, const float* z_max, int N, const float* hist, int K, float* clusters,
                      uint8_t* n);

// One dc-plus Lloyd step (dc_plus_program.cpp's scalar loop): nearest_sums' Moments about the
// centres clusters[3 K l + k] (k < n[l]) and texel::lloyd_update of them, written over the
// texel's clusters (mu, sigma, W, stride 3 K) with n[l] the clusters kept; with `bits`, the
// occupancy bits for each fragment with b > threshold[l],
// bit texel::occupancy_cell(z_min[l], z_max[l], d) of bits[2 l] (cells 0-31) or bits[2 l + 1]
// (32-63), or texel::occupancy_front_cell's bit with front_cells, bits written for every texel of
// a vector with fragments. Texels with n[l] = 0 are left as they were. Without `spreads` (a step
// followed by another, which writes every slot below the n this one leaves and reads only the
// centres) Q is not summed and the kept clusters' sigma is written 0, not the spread; the slots
// past the n kept get 0 as with spreads, so the last step's clusters are the same.
void lloyd_step(const TexelRuns& runs, int K, float* clusters, uint8_t* n, const float* z_min, const float* z_max,
                const float* threshold, uint32_t* bits, bool front_cells = false, bool spreads = true);

// texel::dcplus_pack of dc-plus's q16 texels (format HS_DCPLUS_Q16, with HS_DCPLUS_OCCUPANCY where
// `occupancy`), every texel of the tile: the words of texel l at words[l * stride], stride
// HS_DCPLUS_STRIDE(K, format), from z_min, z_max, the clusters (stride 3 K: mu, sigma, W) and
// bits (2 a texel, read where `occupancy`). The fp16 weights by integer steps, not F16C, so every
// target rounds as half_bits does. With texel_of, the inputs are in slot order (TexelRuns) and the
// words of slot s go to words[texel_of[s] * stride]: the words come out in texel order.
void dcplus_pack_q16(const float* z_min, const float* z_max, const float* clusters, const uint32_t* bits, int K,
                     bool occupancy, uint32_t* words, const uint8_t* texel_of = nullptr);

// uniform's histogram (texel::uniform_bin): B[l * N + uniform_bin(z_min[l], z_max[l], N, d)] += b,
// B zeroed here for the texels with fragments (the others' are left as they were).
void uniform_histogram(const TexelRuns& runs, int N, const float* z_min, const float* z_max, float* B);

// dc's histogram (texel::histogram_bin): B[bin] += b, the first of the texel's n[l] bins that
// holds d, else the nearest mean's. bounds: per texel L[K] then R[K]; mu: K per texel; B: K per
// texel (zeroed here).
void histogram(const TexelRuns& runs, int K, const float* bounds, const float* mu, const uint8_t* n, float* B);

// dc and dc-fused with K = 4 or 8 (dc_kernels), each pass's per-texel step done in registers as a
// vector of texels ends, the state k-major (element k of texel l at [k * kTileTexels + l]) so that
// it loads as vectors, not gathers. Every lane does the scalar loops' operations on its own texel
// in their order (cpu_backend.cpp: the passes and the texel math they call), so the maps are the
// same to the bit. Texels without fragments (z_max < z_min) get n[l] = 0; the other outputs of a
// texel with n[l] = 0 are unspecified, as are mu, L, R at k >= n[l].
bool dc_kernels(int K);
// Pass 2 and the means: the centres texel::initial_centre(k, K, z_min, z_max, init_scale), one
// k-means step about them (HS_ADD_TO_CLUSTER_MEANS) and texel::cluster_means: mu, n.
void dc_means(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
              int32_t* n);
// Pass 3 and the bins: the spread about the nearest of the n means (HS_ADD_TO_CLUSTER_SPREAD),
// texel::cluster_spreads and texel::cluster_bins: L, R.
void dc_spread_bins(const TexelRuns& runs, int K, const float* z_min, const float* z_max, const float* mu,
                    const int32_t* n, float* L, float* R);
// dc-fused's pass 2 and bins: the moments about the initial centres (HS_ADD_TO_CLUSTER_MOMENTS),
// texel::clusters_from_moments and texel::cluster_bins: mu, n, L, R.
void dc_fused_bins(const TexelRuns& runs, int K, float init_scale, const float* z_min, const float* z_max, float* mu,
                   int32_t* n, float* L, float* R);
// Pass 5: B[k] += b into texel::histogram_bin(L, R, mu, n, d); B for the texels with n > 0.
void dc_histogram(const TexelRuns& runs, int K, const float* L, const float* R, const float* mu, const int32_t* n,
                  float* B);

// dom's layers (texel::dom_layer): B[layer] += b with the layer of d - z0[l] against `layer_end`
// (K ends, the same for every texel). B: K per texel (zeroed here).
void dom_layers(const TexelRuns& runs, int K, const float* z0, const float* layer_end, float* B);

}  // namespace sweeps
}  // namespace hs::cpu
