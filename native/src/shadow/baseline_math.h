// Per-texel math of the literature's baselines (CPU only): occupancy maps, adaptive volumetric
// shadow maps, moment shadow maps for transmittance and Fourier opacity maps. Each one's
// accumulation (what a pass does with a texel's fragments) and its optical depth T(s) (what the
// lookup evaluates) live here, next to each other, so the tile programs
// (cpu/baseline_programs.cpp) and VisibilityMap's lookup read one definition.
//
// Depths are the normalised light depths of the fragments (ALGORITHM.md); T(s) sums the optical
// weight b of what lies in front of s, as `exact` does with every fragment.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "core/settings.h"
#include "texel_math_shared.h"

namespace hs::baseline {

// ---------------------------------------------------------------------------------------------
// occ: occupancy maps (built by both backends; the accumulation's two kernels are shared) (Sintorn & Assarsson 2009, "Hair self shadowing and transparency depth
// ordering using occupancy maps"). `bits` occupancy bits over the texel's [z_min, z_max] say
// where hair is; M slabs over the same range hold its optical depth. A slab's optical depth is
// spread evenly over its set bits, and across each set bit linearly, so steps land where the
// hair is and not smeared over the slab. Bit i belongs to slab (i * M) / bits.
inline int occ_bit(float z_min, float z_max, int bits, float d) { return texel::uniform_bin(z_min, z_max, bits, d); }
using texel::occ_sets_bit;
using texel::occ_slab_of_bit;  // shared with the device (texel_math_shared.h)
// The first bit of slab j: the smallest i with (i * M) / bits >= j.
inline int occ_slab_first_bit(int j, int bits, int M) { return (j * bits + M - 1) / M; }

inline uint32_t occ_word(const float* words, int w) {
  uint32_t u;
  std::memcpy(&u, words + w, sizeof u);
  return u;
}
inline void occ_set_bit(float* words, int bit) {
  uint32_t u = occ_word(words, bit / 32) | (1u << (bit % 32));
  std::memcpy(words + bit / 32, &u, sizeof u);
}
inline bool occ_test_bit(const float* words, int bit) { return (occ_word(words, bit / 32) >> (bit % 32)) & 1u; }
// Set bits in [begin, end).
inline int occ_count(const float* words, int begin, int end) {
  int n = 0;
  for (int i = begin; i < end;) {
    const int w = i / 32, lo = i % 32, hi = std::min(32, lo + (end - i));
    const uint32_t mask = (hi == 32 ? ~0u : ((1u << hi) - 1u)) & ~((1u << lo) - 1u);
    n += __builtin_popcount(occ_word(words, w) & mask);
    i += hi - lo;
  }
  return n;
}

// T(s) of an occ texel: slabs B[M], bits over [z_min, z_max] (z_max < z_min: no fragment).
inline float occ_optical_depth(float z_min, float z_max, const float* B, int M, const float* words, int bits,
                               float s) {
  if (!(z_max >= z_min) || !(s > z_min)) return 0.0f;  // nothing in front of s
  float total = 0.0f;
  for (int j = 0; j < M; ++j) total += B[j];
  if (!(z_max > z_min) || s > z_max) return total;  // one depth (a step there), or behind all
  const float x = (s - z_min) / (z_max - z_min) * float(bits);
  const int i = std::min(bits - 1, std::max(0, int(x)));
  const float frac = std::min(1.0f, std::max(0.0f, x - float(i)));
  const int j = occ_slab_of_bit(i, bits, M);
  float T = 0.0f;
  for (int k = 0; k < j; ++k) T += B[k];
  const int first = occ_slab_first_bit(j, bits, M), end = occ_slab_first_bit(j + 1, bits, M);
  const int set = occ_count(words, first, end);
  // A slab whose fragments all fell below the bit threshold has no set bit: ramp over the slab.
  const float part = set == 0 ? (x - float(first)) / float(end - first)
                              : (float(occ_count(words, first, i)) + (occ_test_bit(words, i) ? frac : 0.0f)) /
                                    float(set);
  return T + B[j] * std::min(1.0f, std::max(0.0f, part));
}

// ---------------------------------------------------------------------------------------------
// avsm: adaptive volumetric shadow maps (Salvi et al. 2010) for thin occluders: the texel's
// optical depth as a curve of at most N nodes (d_i, T_i), T_i the optical depth just behind d_i,
// stepping at each node (a hair fragment is a step: its entry and exit coincide). Fragments are
// inserted as they come; when the curve has N + 1 nodes, one is removed: the one whose removal
// changes the area under the curve least. Removing node i moves its step ΔT_i = T_i - T_{i-1} to
// a neighbour's depth (to d_{i+1}: area ΔT_i (d_{i+1} - d_i); or, merging it into d_{i-1}, area
// ΔT_i (d_i - d_{i-1})), so every removal keeps the total. With at most N distinct fragment
// depths the curve is exact.
struct AvsmCurve {
  int n = 0;
  float depth[kMaxAvsmNodes + 1];  // one over N while a removal is due
  float T[kMaxAvsmNodes + 1];
};

// Inserts a fragment (d, b) into a curve of at most N nodes.
inline void avsm_insert(AvsmCurve& c, int N, float d, float b) {
  int p = 0;
  while (p < c.n && c.depth[p] < d) ++p;
  if (p < c.n && c.depth[p] == d) {
    for (int i = p; i < c.n; ++i) c.T[i] += b;
    return;
  }
  for (int i = c.n; i > p; --i) c.depth[i] = c.depth[i - 1], c.T[i] = c.T[i - 1] + b;
  c.depth[p] = d;
  c.T[p] = (p > 0 ? c.T[p - 1] : 0.0f) + b;
  ++c.n;
  if (c.n <= N) return;
  // Full: the cheapest removal. Candidates in order; ties keep the first.
  int best = -1;
  bool forward = true;
  float best_area = INFINITY;
  for (int i = 0; i < c.n; ++i) {
    const float dT = c.T[i] - (i > 0 ? c.T[i - 1] : 0.0f);
    if (i + 1 < c.n) {
      const float area = dT * (c.depth[i + 1] - c.depth[i]);
      if (area < best_area) best_area = area, best = i, forward = true;
    }
    if (i > 0) {
      const float area = dT * (c.depth[i] - c.depth[i - 1]);
      if (area < best_area) best_area = area, best = i, forward = false;
    }
  }
  // Forward: node i's step joins node i + 1 (T_{i+1} already holds it): drop node i. Backward: it
  // joins node i - 1, which takes T_i: drop node i after copying.
  if (!forward) c.T[best - 1] = c.T[best];
  for (int i = best; i + 1 < c.n; ++i) c.depth[i] = c.depth[i + 1], c.T[i] = c.T[i + 1];
  --c.n;
}

// T(s) from the stored nodes (unused ones at HS_NO_FRAGMENT_DEPTH holding the total).
inline float avsm_optical_depth(const float* depth, const float* T, int N, float s) {
  float t = 0.0f;
  for (int i = 0; i < N && depth[i] < s; ++i) t = T[i];
  return t;
}

// ---------------------------------------------------------------------------------------------
// moments: moment shadow maps for transmittance, as in moment-based order-independent
// transparency (Münstermann, Krumpen, Klein, Peters 2018). Per texel b0 = Σ b and the power
// moments b_j = Σ b z^j / b0, j = 1..m (m = 4, 6, 8), of the depth z mapped from [z_min, z_max]
// to [-1, 1]. The optical depth in front of s is b0 times a bound on the fraction of the weight
// in front of s, from the Hamburger moment problem: with n = m / 2, the kernel polynomial
// c(z) = Σ c_j z^j solving B c = (1, z_s, ..., z_s^n) (B the Hankel matrix of the moments) has n
// real roots; with z_s they are the support of a distribution with these moments, and the
// weights of the roots in front of z_s give the lower bound, plus z_s's own weight the upper one.
// MBOIT takes the lower bound plus β times z_s's weight (β 0.25 its "overestimation") and blends
// the moments with a bias vector (against an ill-conditioned B) by `bias`. All in double.
using hs::kMaxMomentPairs;  // core/settings.h

// MBOIT's bias vectors for depths in [-1, 1] (moments 1..m; odd ones 0).
inline const double* moment_bias_vector(int m) {
  static const double b4[4] = {0.0, 0.375, 0.0, 0.375};
  static const double b6[6] = {0.0, 0.48, 0.0, 0.451, 0.0, 0.45};
  static const double b8[8] = {0.0, 0.75, 0.0, 0.67666666666666664, 0.0, 0.63, 0.0, 0.60030303030303034};
  return m == 4 ? b4 : m == 6 ? b6 : b8;
}

inline double moment_z(float z_min, float z_max, double d) { return 2.0 * (d - z_min) / (double(z_max) - z_min) - 1.0; }

// Adds a fragment at normalised depth z in [-1, 1] with weight b to the sums b0, Σ b z^j.
inline void moments_add(double* sums, int m, double z, double b) {
  double zj = 1.0;
  sums[0] += b;
  for (int j = 1; j <= m; ++j) zj *= z, sums[j] += b * zj;
}

// Real roots of c_0 + c_1 z + ... + c_n z^n (n <= 4) known to have n real simple roots: Newton
// from above the largest root (monotone for a real-rooted polynomial), deflation, then each root
// polished on the full polynomial. Returns the count found.
inline int real_roots(const double* c, int n, double* roots) {
  double q[kMaxMomentPairs + 1];
  for (int j = 0; j <= n; ++j) q[j] = c[j];
  const auto eval = [](const double* p, int deg, double x, double& dp) {
    double v = p[deg];
    dp = 0.0;
    for (int j = deg - 1; j >= 0; --j) dp = dp * x + v, v = v * x + p[j];
    return v;
  };
  int found = 0;
  for (int deg = n; deg >= 1; --deg) {
    if (q[deg] == 0.0 || !std::isfinite(q[deg])) break;
    double x;
    if (deg == 1) {
      x = -q[0] / q[1];
    } else {
      double bound = 0.0;  // Cauchy: every root lies within 1 + max |q_j / q_deg|
      for (int j = 0; j < deg; ++j) bound = std::max(bound, std::fabs(q[j] / q[deg]));
      x = 1.0 + bound;
      for (int it = 0; it < 200; ++it) {
        double dp;
        const double v = eval(q, deg, x, dp);
        if (dp == 0.0) break;
        const double step = v / dp;
        x -= step;
        if (std::fabs(step) <= 1e-15 * (1.0 + std::fabs(x))) break;
      }
    }
    for (int it = 0; it < 3; ++it) {  // polish on the undeflated polynomial
      double dp;
      const double v = eval(c, n, x, dp);
      if (dp == 0.0) break;
      x -= v / dp;
    }
    roots[found++] = x;
    // Deflate by (z - x): synthetic division.
    double carry = q[deg];
    for (int j = deg - 1; j >= 0; --j) {
      const double next = q[j] + carry * x;
      q[j] = carry;
      carry = next;
    }
  }
  return found;
}

// The bound on the fraction of the weight strictly in front of z_s, for normalised moments
// b[0..m] (b[0] = 1, not yet biased): lower (beta = 0) to upper (beta = 1).
inline double moments_fraction_in_front(const double* moments, int m, double z_s, double bias, double beta) {
  const int n = m / 2;
  double b[2 * kMaxMomentPairs + 1];
  const double* bv = moment_bias_vector(m);
  b[0] = 1.0;
  for (int j = 1; j <= m; ++j) b[j] = (1.0 - bias) * moments[j] + bias * bv[j - 1];
  // Cholesky of the Hankel matrix B_ij = b_{i+j}, i, j = 0..n.
  double L[kMaxMomentPairs + 1][kMaxMomentPairs + 1] = {};
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= i; ++j) {
      double s = b[i + j];
      for (int k = 0; k < j; ++k) s -= L[i][k] * L[j][k];
      if (i == j) {
        if (!(s > 0.0)) return std::min(1.0, std::max(0.0, beta));  // singular: no information
        L[i][i] = std::sqrt(s);
      } else {
        L[i][j] = s / L[j][j];
      }
    }
  double c[kMaxMomentPairs + 1], y[kMaxMomentPairs + 1];
  double zp = 1.0;
  for (int i = 0; i <= n; ++i) {
    double s = zp;
    for (int k = 0; k < i; ++k) s -= L[i][k] * y[k];
    y[i] = s / L[i][i];
    zp *= z_s;
  }
  for (int i = n; i >= 0; --i) {
    double s = y[i];
    for (int k = i + 1; k <= n; ++k) s -= L[k][i] * c[k];
    c[i] = s / L[i][i];
  }
  // Support: z_s and the kernel polynomial's roots; the indicator of "in front" interpolated on
  // it (beta at z_s itself), and the bound is that polynomial's expectation: Σ_j p_j b_j.
  double z[kMaxMomentPairs + 1], f[kMaxMomentPairs + 1];
  z[0] = z_s, f[0] = beta;
  const int r = real_roots(c, n, z + 1);
  for (int i = 1; i <= r; ++i) f[i] = z[i] < z_s ? 1.0 : 0.0;
  const int pts = r + 1;
  // Newton's divided differences, then the Newton form expanded into monomial coefficients.
  double dd[kMaxMomentPairs + 1];
  for (int i = 0; i < pts; ++i) dd[i] = f[i];
  for (int k = 1; k < pts; ++k)
    for (int i = pts - 1; i >= k; --i) dd[i] = (dd[i] - dd[i - 1]) / (z[i] - z[i - k]);
  double p[kMaxMomentPairs + 1] = {};
  p[0] = dd[pts - 1];
  int deg = 0;
  for (int k = pts - 2; k >= 0; --k) {  // p = p * (z - z_k) + dd_k
    for (int j = deg + 1; j >= 1; --j) p[j] = p[j - 1] - z[k] * p[j];
    p[0] = -z[k] * p[0] + dd[k];
    ++deg;
  }
  double fraction = 0.0;
  for (int j = 0; j <= deg; ++j) fraction += p[j] * b[j];
  return std::min(1.0, std::max(0.0, fraction));
}

// T(s) of a moments texel: z_min, z_max, b0, b_1..b_m (normalised) as stored.
inline float moments_optical_depth(float z_min, float z_max, float b0, const float* normalised, int m, float bias,
                                   float beta, float s) {
  if (!(b0 > 0.0f) || !(z_max >= z_min) || !(s > z_min)) return 0.0f;  // nothing in front of s
  if (!(z_max > z_min) || s > z_max) return b0;
  double moments[2 * kMaxMomentPairs + 1];
  moments[0] = 1.0;
  for (int j = 1; j <= m; ++j) moments[j] = normalised[j - 1];
  return float(double(b0) * moments_fraction_in_front(moments, m, moment_z(z_min, z_max, s), bias, beta));
}

// ---------------------------------------------------------------------------------------------
// fom: Fourier opacity maps (Jansen & Bavoil 2010). The optical-depth density over the texel's
// [z_min, z_max], mapped to one period u in [0, 1], as a truncated Fourier series:
// a_0 = 2 Σ b, a_k = 2 Σ b cos(2πk u), b_k = 2 Σ b sin(2πk u), k = 1..N. Its integral from 0 is
//   T(u) = a_0 u / 2 + Σ_k (a_k sin(2πk u) + b_k (1 - cos(2πk u))) / (2πk),
// which rings where the density steps; the lookup clamps it to [0, total] and makes it
// non-decreasing (fom_optical_depth). A constant density over the range has a_k = b_k = 0 and is
// exact.
inline constexpr double kTwoPi = 6.283185307179586;

inline double fom_u(float z_min, float z_max, double d) { return (d - z_min) / (double(z_max) - z_min); }

// Adds a fragment at u with weight b to a[0..N], b[0..N-1] (the sines), by the angle recurrence.
inline void fom_add(double* a, double* sn, int N, double u, double b) {
  const double c1 = std::cos(kTwoPi * u), s1 = std::sin(kTwoPi * u);
  double ck = 1.0, sk = 0.0;
  a[0] += 2.0 * b;
  for (int k = 1; k <= N; ++k) {
    const double c = ck * c1 - sk * s1;
    sk = sk * c1 + ck * s1;
    ck = c;
    a[k] += 2.0 * b * ck;
    sn[k - 1] += 2.0 * b * sk;
  }
}

// The integrated series at u (unclamped).
inline double fom_series(const float* a, const float* sn, int N, double u) {
  const double c1 = std::cos(kTwoPi * u), s1 = std::sin(kTwoPi * u);
  double ck = 1.0, sk = 0.0, T = 0.5 * double(a[0]) * u;
  for (int k = 1; k <= N; ++k) {
    const double c = ck * c1 - sk * s1;
    sk = sk * c1 + ck * s1;
    ck = c;
    T += (double(a[k]) * sk + double(sn[k - 1]) * (1.0 - ck)) / (kTwoPi * double(k));
  }
  return T;
}

// The series' derivative: the reconstructed density at u.
inline double fom_density(const float* a, const float* sn, int N, double u) {
  const double c1 = std::cos(kTwoPi * u), s1 = std::sin(kTwoPi * u);
  double ck = 1.0, sk = 0.0, d = 0.5 * double(a[0]);
  for (int k = 1; k <= N; ++k) {
    const double c = ck * c1 - sk * s1;
    sk = sk * c1 + ck * s1;
    ck = c;
    d += double(a[k]) * ck + double(sn[k - 1]) * sk;
  }
  return d;
}

// T(s) of a fom texel: z_min, z_max, a_0..a_N, b_1..b_N as stored. The series clamped to
// [0, total] and made non-decreasing by its running maximum over [0, u]: its values on a grid of
// 4N cells (a quarter of the shortest wavelength each) and its local maxima, where the density
// changes sign from + to - between two grid points (found by bisection). A maximum is missed only
// where the density changes sign twice within one cell. A constant density is exact.
inline float fom_optical_depth(float z_min, float z_max, const float* a, const float* sn, int N, float s) {
  if (!(z_max >= z_min) || !(s > z_min)) return 0.0f;
  const double total = 0.5 * double(a[0]);
  if (!(z_max > z_min) || s > z_max) return float(total);
  const double u = fom_u(z_min, z_max, s);
  const auto clamped = [&](double v) { return std::min(total, std::max(0.0, fom_series(a, sn, N, v))); };
  const auto peak = [&](double lo, double hi) {  // density > 0 at lo, < 0 at hi
    for (int it = 0; it < 24; ++it) {
      const double mid = 0.5 * (lo + hi);
      (fom_density(a, sn, N, mid) > 0.0 ? lo : hi) = mid;
    }
    return clamped(0.5 * (lo + hi));
  };
  const int G = 4 * N;
  double running = 0.0, prev_u = 0.0, prev_d = fom_density(a, sn, N, 0.0);  // the series is 0 at u = 0
  for (int i = 1;; ++i) {
    const double ui = std::min(u, double(i) / G);
    const double di = fom_density(a, sn, N, ui);
    if (prev_d > 0.0 && di < 0.0) running = std::max(running, peak(prev_u, ui));
    running = std::max(running, clamped(ui));
    if (ui >= u) break;
    prev_u = ui, prev_d = di;
  }
  return float(running);
}

}  // namespace hs::baseline
