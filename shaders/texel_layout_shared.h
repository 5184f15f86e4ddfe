// The per-texel layouts of the visibility maps (hs::VisibilityMap::texels) and their sentinels,
// shared by the C++ core (shadow/method_plan.h) and the shaders that write or decode them. This
// file compiles as GLSL (included by shaders/*.comp) and as C++. Offsets are in floats from a
// texel's first float; K is the method's layer count (clusters, bins, slices or layers).
#ifndef HS_TEXEL_LAYOUT_SHARED_H
#define HS_TEXEL_LAYOUT_SHARED_H

// z_min / z0 of a texel no fragment reached: outside the normalised depth range [0, 1].
#define HS_NO_FRAGMENT_DEPTH 2.0
// Opaque depth of a texel or pixel no mesh covers: behind every receiver.
#define HS_NO_OCCLUDER_DEPTH 3.0e38

// dc, dc-fused: L[k] at k, R[k] at K + k, B[k] at 2K + k (dropped clusters have B = 0).
#define HS_BINS_LEFT_AT(K) 0
#define HS_BINS_RIGHT_AT(K) (K)
#define HS_BINS_WEIGHT_AT(K) (2 * (K))
#define HS_BINS_STRIDE(K) (3 * (K))
// uniform: z_min, z_max, then B[j] for N bins between them.
#define HS_UNIFORM_Z_MIN_AT 0
#define HS_UNIFORM_Z_MAX_AT 1
#define HS_UNIFORM_WEIGHT_AT 2
#define HS_UNIFORM_STRIDE(N) ((N) + 2)
// osm: B[j] for N slices over [0, 1].
#define HS_OSM_WEIGHT_AT 0
#define HS_OSM_STRIDE(N) (N)
// dom: z0 (the front depth), then B[k] for K layers measured from it.
#define HS_DOM_FRONT_AT 0
#define HS_DOM_WEIGHT_AT 1
#define HS_DOM_STRIDE(K) ((K) + 1)
// depth: z_min of the fragments that cover the texel's centre.
#define HS_DEPTH_Z_AT 0
#define HS_DEPTH_STRIDE 1

// The literature's baselines (CPU only; shadow/baseline_math.h):
// occ: z_min, z_max, B[M] per slab of [z_min, z_max], then the occupancy bits, 32 per float slot
// (bit i of the range in slot i / 32, bit i % 32, read as uint32).
#define HS_OCC_Z_MIN_AT 0
#define HS_OCC_Z_MAX_AT 1
#define HS_OCC_SLAB_AT 2
#define HS_OCC_BITS_AT(M) (2 + (M))
#define HS_OCC_STRIDE(M, BITS) (2 + (M) + (BITS) / 32)
// avsm: depth[N] of the nodes (HS_NO_FRAGMENT_DEPTH where unused), then T[N], the optical depth
// just behind each node (unused nodes hold the total).
#define HS_AVSM_DEPTH_AT 0
#define HS_AVSM_T_AT(N) (N)
#define HS_AVSM_STRIDE(N) (2 * (N))
// moments: z_min, z_max, b0 = the total optical depth, then b_j / b0 for j = 1..M, the power moments
// of the depth mapped from [z_min, z_max] to [-1, 1], weighted by b.
#define HS_MOMENTS_Z_MIN_AT 0
#define HS_MOMENTS_Z_MAX_AT 1
#define HS_MOMENTS_B0_AT 2
#define HS_MOMENTS_STRIDE(M) ((M) + 3)
// fom: z_min, z_max, a_0, a_k for k = 1..N, then b_k for k = 1..N: the Fourier series of the
// optical-depth density over [z_min, z_max] mapped to one period [0, 1].
#define HS_FOM_Z_MIN_AT 0
#define HS_FOM_Z_MAX_AT 1
#define HS_FOM_A_AT 2
#define HS_FOM_B_AT(N) (3 + (N))
#define HS_FOM_STRIDE(N) (2 * (N) + 3)
// dc-plus: z_min, z_max (fp32; z_min = HS_NO_FRAGMENT_DEPTH where no fragment), then K clusters,
// then the occupancy bits (two words, bit j of 64 covering [z_min, z_max] cell j) if the format
// has them. fp32: mu[K], sigma[K], W[K]. q16 (HS_DCPLUS_Q16): word k = unorm16 of (mu_k - z_min)
// / (z_max - z_min) | unorm16 of sigma_k / (z_max - z_min) << 16, then W in fp16 pairs (packHalf2x16,
// W_{2i} low). The format bits say which; a map stores them (VisibilityMap::format).
#define HS_DCPLUS_Q16 1u        // 16-bit storage
#define HS_DCPLUS_OCCUPANCY 2u  // 64 occupancy bits
#define HS_DCPLUS_RAMP 4u       // clusters are the paper's ramps over their bins (W from a histogram)
#define HS_DCPLUS_FRONT_CELLS 8u  // with OCCUPANCY: the cells widen toward z_max (occupancy_edge)
#define HS_DCPLUS_Z_MIN_AT 0
#define HS_DCPLUS_Z_MAX_AT 1
#define HS_DCPLUS_CLUSTERS_AT 2
#define HS_DCPLUS_CLUSTER_WORDS(K, format) (((format) & HS_DCPLUS_Q16) != 0u ? (K) + ((K) + 1) / 2 : 3 * (K))
#define HS_DCPLUS_BITS_AT(K, format) (HS_DCPLUS_CLUSTERS_AT + HS_DCPLUS_CLUSTER_WORDS(K, format))
#define HS_DCPLUS_STRIDE(K, format) \
  (HS_DCPLUS_BITS_AT(K, format) + (((format) & HS_DCPLUS_OCCUPANCY) != 0u ? 2 : 0))

#endif  // HS_TEXEL_LAYOUT_SHARED_H
