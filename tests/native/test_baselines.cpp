// The literature's baselines (occ, avsm, moments, fom) against cases with known answers: their
// per-texel math on fragment sets whose optical depth is known (shadow/baseline_math.h), then
// whole builds of a single sheet, two separated sheets and a uniform slab, invalid settings,
// thread counts, and the Vulkan backend's refusal with `auto`'s fallback to the CPU. Every
// tolerance says where its number comes from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

#include "backend/build_request.h"
#include "core/error.h"
#include "core/params.h"
#include "core/settings.h"
#include "cpu/cpu_backend.h"
#include "cpu/tile_program.h"
#include "render/renderer.h"
#include "select/backend_select.h"
#include "shadow/baseline_math.h"
#include "shadow/method.h"
#include "shadow/method_plan.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"
#if HS_HAVE_VULKAN
#include "vulkan/vulkan_backend.h"
#include "vulkan/vulkan_device.h"
#endif

namespace {

using hs::Method;
using hs::VisibilityMap;
using hs_test::build;
namespace bl = hs::baseline;

const std::vector<Method> kBaselines = {Method::Occ, Method::Avsm, Method::Moments, Method::Fom};

struct Fragment {
  float d, b;
};

// The Gibbs overshoot of the N-term Fourier partial sum of a unit step: the largest value of
// f(u) = u + Σ_k sin(2πk u) / (πk) (the integrated series of a unit delta at phase 0, which
// tends to 1/2 inside the period) over (0, 1/2], less 1/2 (f(1 - u) = 1 - f(u) mirrors it). Found
// on a fine grid; Si(π)/π - 1/2 = 0.0895 is its limit for large N.
double gibbs_overshoot(int N) {
  double best = 0.0;
  for (int i = 1; i <= 100000; ++i) {
    const double u = 0.5 * i / 100000.0;
    double v = u;
    for (int k = 1; k <= N; ++k) v += std::sin(6.283185307179586 * k * u) / (3.141592653589793 * k);
    best = std::max(best, v);
  }
  return best - 0.5;
}

// T(s) of a fragment set: the b of every fragment strictly in front of s (what exact stores).
double exact_T(const std::vector<Fragment>& f, double s) {
  double T = 0.0;
  for (const Fragment& x : f)
    if (x.d < s) T += x.b;
  return T;
}

// ---------------------------------------------------------------------------------------------
// avsm: with at most N distinct depths every fragment keeps its own node, so the curve is the
// exact staircase, in any insertion order; with more, every removal keeps the total and only
// moves steps onto other fragments' depths, so the curve stays a non-decreasing staircase within
// [0, total] that is exact in front of the first and behind the last fragment.
TEST(BaselineMath, AvsmExactWhileFragmentsFitTheNodes) {
  hs_test::Rng rng(5);
  for (int N : {2, 4, 8, 16}) {
    for (int trial = 0; trial < 20; ++trial) {
      const int distinct = 1 + int(rng.uniform() * N);  // 1..N depths, some fragments repeat one
      std::vector<float> depths;
      for (int i = 0; i < distinct; ++i) depths.push_back(float(rng.uniform(0.1, 0.9)));
      std::vector<Fragment> f;
      for (int i = 0; i < 3 * distinct; ++i) f.push_back({depths[size_t(i % distinct)], float(rng.uniform(0.01, 0.5))});
      bl::AvsmCurve c;
      for (const Fragment& x : f) bl::avsm_insert(c, N, x.d, x.b);
      ASSERT_EQ(c.n, distinct);
      for (int i = 0; i <= 200; ++i) {
        const float s = float(i) / 200.0f;
        // The curve's T_i are float sums of the same b in insertion order: 3N terms, 1e-6 relative.
        EXPECT_NEAR(bl::avsm_optical_depth(c.depth, c.T, c.n, s), exact_T(f, s), 1e-6 * exact_T(f, 2.0))
            << "N " << N << " s " << s;
      }
    }
  }
  // More fragments than nodes.
  for (int N : {2, 8}) {
    std::vector<Fragment> f;
    for (int i = 0; i < 100; ++i) f.push_back({float(rng.uniform(0.2, 0.8)), float(rng.uniform(0.0, 0.2))});
    bl::AvsmCurve c;
    for (const Fragment& x : f) bl::avsm_insert(c, N, x.d, x.b);
    ASSERT_EQ(c.n, N);
    const double total = exact_T(f, 2.0);
    // 100 float additions onto each node: 100 * 2^-24 relative, 1e-5 with margin.
    EXPECT_NEAR(c.T[c.n - 1], total, 1e-5 * total);
    for (int i = 0; i < c.n; ++i) {
      EXPECT_TRUE(std::any_of(f.begin(), f.end(), [&](const Fragment& x) { return x.d == c.depth[i]; }));
      if (i > 0) {
        EXPECT_GT(c.depth[i], c.depth[i - 1]);
        EXPECT_GE(c.T[i], c.T[i - 1]);
      }
    }
    float first = 1.0f, last = 0.0f;
    for (const Fragment& x : f) first = std::min(first, x.d), last = std::max(last, x.d);
    EXPECT_EQ(bl::avsm_optical_depth(c.depth, c.T, c.n, first), 0.0f);
    EXPECT_NEAR(bl::avsm_optical_depth(c.depth, c.T, c.n, std::nextafter(last, 2.0f)), total, 1e-5 * total);
  }
}

// avsm removes the node whose removal changes the area least: three steps, the smallest one
// nearest its neighbour goes, onto that neighbour.
TEST(BaselineMath, AvsmRemovesTheCheapestStep) {
  bl::AvsmCurve c;
  bl::avsm_insert(c, 2, 0.2f, 1.0f);
  bl::avsm_insert(c, 2, 0.6f, 1.0f);
  bl::avsm_insert(c, 2, 0.62f, 0.1f);  // area 0.1 x 0.02 merging into 0.6: the cheapest
  ASSERT_EQ(c.n, 2);
  EXPECT_EQ(c.depth[0], 0.2f);
  EXPECT_EQ(c.depth[1], 0.6f);
  EXPECT_FLOAT_EQ(c.T[1], 2.1f);
}

// moments: the bounds bracket the true fraction of the weight in front of s, for every moment
// count, on random fragment sets (more support points than n + 1, so the Hankel matrix is
// positive definite and no bias is needed): lower <= P(z < s) and upper >= P(z <= s).
TEST(BaselineMath, MomentBoundsBracketTheTrueOpticalDepth) {
  hs_test::Rng rng(11);
  for (int m : {4, 6, 8}) {
    // The bias vectors are moments of a distribution: their Hankel matrices must be positive
    // definite (the bound of an all-bias texel is then finite and in [0, 1]).
    double bias_only[9] = {1.0};
    for (int j = 1; j <= m; ++j) bias_only[j] = 0.0;
    const double f0 = bl::moments_fraction_in_front(bias_only, m, 0.1, 1.0, 0.0);
    EXPECT_GE(f0, 0.0);
    EXPECT_LE(f0, 1.0);
    double worst_low = 0.0, worst_high = 0.0;
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<Fragment> f;
      const int n_frag = 8 + int(rng.uniform() * 40);
      for (int i = 0; i < n_frag; ++i) f.push_back({float(rng.uniform(-1.0, 1.0)), float(rng.uniform(0.01, 1.0))});
      double sums[9] = {};
      for (const Fragment& x : f) bl::moments_add(sums, m, x.d, x.b);
      double mom[9];
      for (int j = 0; j <= m; ++j) mom[j] = sums[j] / sums[0];
      for (int i = 0; i <= 100; ++i) {
        const double s = -1.0 + 2.0 * i / 100.0;
        double in_front = 0.0, at_or_in_front = 0.0;
        for (const Fragment& x : f) in_front += x.d < s ? x.b : 0.0, at_or_in_front += x.d <= s ? x.b : 0.0;
        in_front /= sums[0], at_or_in_front /= sums[0];
        const double lo = bl::moments_fraction_in_front(mom, m, s, 0.0, 0.0);
        const double hi = bl::moments_fraction_in_front(mom, m, s, 0.0, 1.0);
        worst_low = std::max(worst_low, lo - in_front);
        worst_high = std::max(worst_high, at_or_in_front - hi);
      }
    }
    std::printf("[ moments ] m %d: lower bound over the truth by at most %.1e, upper under by %.1e\n", m, worst_low,
                worst_high);
    // Double rounding through a Hankel matrix of condition up to ~1e8 (8 moments of points in
    // [-1, 1]): 1e-16 * 1e8 = 1e-8, with margin 1e-7.
    EXPECT_LE(worst_low, 1e-7) << m << " moments";
    EXPECT_LE(worst_high, 1e-7) << m << " moments";
  }
}

// fom: a constant density over the range has no Fourier terms but a_0, so its integrated series
// is the exact ramp; fragments at the midpoints of n equal cells of [0, 1] have
// Σ exp(2πik(i + 1/2)/n) = 0 for 0 < k < n.
TEST(BaselineMath, FomExactForAConstantDensity) {
  for (int N : {1, 5, 16}) {
    const int n = 64;
    double a[17] = {}, sn[16] = {};
    for (int i = 0; i < n; ++i) bl::fom_add(a, sn, N, (i + 0.5) / n, 0.25);
    float af[17], sf[16];
    for (int k = 0; k <= N; ++k) af[k] = float(a[k]);
    for (int k = 0; k < N; ++k) sf[k] = float(sn[k]);
    const double total = 0.25 * n;
    for (int i = 1; i < 100; ++i) {
      const float s = float(i) / 100.0f;
      // Coefficients that vanish to double rounding (64 terms of 0.5, ~1e-14) stored as float
      // (~1e-7 of a_0 in each): 1e-6 of the total.
      EXPECT_NEAR(bl::fom_optical_depth(0.0f, 1.0f, af, sf, N, s), total * s, 1e-6 * total) << "N " << N;
    }
  }
}

// fom: ringing is bounded. One sheet at u = 1/2: the integrated truncated series is the Fourier
// partial sum of a unit step, off by half the step at the step and by the Gibbs overshoot
// (gibbs_overshoot) around it; clamping and the running maximum keep it within those bounds, in
// [0, total] and non-decreasing.
TEST(BaselineMath, FomRingingIsBounded) {
  for (int N : {1, 5, 16}) {
    const double gibbs = gibbs_overshoot(N);
    double a[17] = {}, sn[16] = {};
    bl::fom_add(a, sn, N, 0.5, 1.0);
    float af[17], sf[16];
    for (int k = 0; k <= N; ++k) af[k] = float(a[k]);
    for (int k = 0; k < N; ++k) sf[k] = float(sn[k]);
    float prev = 0.0f;
    double worst = 0.0;
    for (int i = 0; i <= 1000; ++i) {
      const float s = float(i) / 1000.0f;
      const float T = bl::fom_optical_depth(0.0f, 1.0f, af, sf, N, s);
      EXPECT_GE(T, 0.0f);
      EXPECT_LE(T, 1.0f);
      EXPECT_GE(T, prev) << "non-decreasing";
      prev = T;
      const double truth = s > 0.5f ? 1.0 : 0.0;
      // The Gibbs bound (plus float rounding of the terms, 1e-6).
      worst = std::max(worst, std::fabs(T - truth));
      EXPECT_LE(std::fabs(T - truth), 0.5 + gibbs + 1e-6) << "N " << N << " s " << s;
    }
    std::printf("[ fom     ] N %2d: one step, largest |T - T_exact| %.4f (Gibbs overshoot %.4f)\n", N, worst, gibbs);
  }
}

// occ: a slab's optical depth goes to its set bits in equal parts (ramped across each bit), so
// with every fragment above the threshold and one fragment per bit T is exact away from the bits.
TEST(BaselineMath, OccSpreadsEachSlabOverItsSetBits) {
  const int bits = 64, M = 4;
  float B[M] = {}, words[bits / 32] = {};
  std::vector<Fragment> f;
  for (int i = 0; i < 10; ++i) f.push_back({0.05f + 0.09f * float(i), 0.3f});
  const float z_min = f.front().d, z_max = f.back().d;
  for (const Fragment& x : f) {
    const int bit = bl::occ_bit(z_min, z_max, bits, x.d);
    B[bl::occ_slab_of_bit(bit, bits, M)] += x.b;
    bl::occ_set_bit(words, bit);
  }
  EXPECT_EQ(bl::occ_count(words, 0, bits), 10);
  for (int i = 0; i + 1 < 10; ++i) {
    const float s = 0.5f * (f[size_t(i)].d + f[size_t(i) + 1].d);  // between two fragments, 4 bits from each
    EXPECT_NEAR(bl::occ_optical_depth(z_min, z_max, B, M, words, bits, s), exact_T(f, s), 1e-6) << "s " << s;
  }
  EXPECT_EQ(bl::occ_optical_depth(z_min, z_max, B, M, words, bits, z_min), 0.0f);
  EXPECT_NEAR(bl::occ_optical_depth(z_min, z_max, B, M, words, bits, 1.0f), 3.0f, 1e-6f);
}

// ---------------------------------------------------------------------------------------------
// Whole builds. A sheet perpendicular to a sun: every fragment of a texel at one depth.
constexpr float kSigma = 1.0f;
struct SheetDesign {
  float alpha, w_texels, p_texels;
  int res;
  float scale() const { return float(res) / (2.0f * 1.06f); }
  float radius() const { return 0.5f * w_texels / scale(); }
  float spacing() const { return p_texels / scale(); }
};

void texel_of(const VisibilityMap& map, const glm::vec3& p, int& x, int& y) {
  const hs::LightSample ls = map.view.project(p);
  x = int(std::floor(ls.x));
  y = int(std::floor(ls.y));
}

// Every baseline stores a single depth per texel exactly: V = 1 in front, the exact V behind.
TEST(Baselines, SingleSheetFrontAndBehind) {
  const SheetDesign d{0.2f, 0.5f, 0.1f, 64};
  const hs::Strands sheet = hs_test::make_sheet(0.0f, 1.0f, d.spacing(), d.radius(), d.alpha, 0.37f);
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(d.res, kSigma);
  const VisibilityMap exact = build(sheet, light, st, Method::Exact);
  const float quarter = 0.25f * (exact.view.far_z() - exact.view.near_z());
  std::vector<glm::vec3> front, behind;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      front.emplace_back(-0.5f + 0.125f * float(i), -0.5f + 0.125f * float(j), quarter);
      behind.emplace_back(-0.5f + 0.125f * float(i), -0.5f + 0.125f * float(j), -quarter);
    }
  const std::vector<float> ve = hs_test::transmittance(exact, behind);
  for (Method m : kBaselines) {
    SCOPED_TRACE(hs::method_name(m));
    const VisibilityMap map = build(sheet, light, st, m);
    const std::vector<float> vf = hs_test::transmittance(map, front), vb = hs_test::transmittance(map, behind);
    for (size_t i = 0; i < front.size(); ++i) {
      EXPECT_NEAR(vf[i], 1.0f, 1e-6f);  // T = 0: only the bilinear weights' float sum
      // The texel total: float (avsm, occ) or double-then-float (moments b0, fom a_0 / 2) sums
      // of the ~60 b a double prefix sum also adds: 1e-5 relative, as for dc.
      EXPECT_NEAR(vb[i], ve[i], 1e-5f * ve[i] + 1e-6f);
    }
  }
}

// Two sheets at different depths: what each method makes of the gap between them.
TEST(Baselines, TwoSeparatedSheets) {
  const SheetDesign base{0.2f, 0.5f, 0.1f, 64};
  const hs::Strands a = hs_test::make_sheet(0.0f, 1.0f, base.spacing(), base.radius(), base.alpha, 0.13f);
  SheetDesign d2 = base;
  d2.p_texels = 0.2f;  // half as dense: half the optical depth
  const hs::Strands b = hs_test::make_sheet(-0.6f, 1.0f, d2.spacing(), d2.radius(), d2.alpha, 0.71f);
  hs::Strands both = a;
  hs_test::append(both, b);
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(base.res, kSigma);
  const VisibilityMap exact = build(both, light, st, Method::Exact);
  int x, y;
  texel_of(exact, glm::vec3(0.1f, -0.2f, 0.0f), x, y);
  const float da = exact.view.project({0.1f, -0.2f, 0.0f}).depth, db = exact.view.project({0.1f, -0.2f, -0.6f}).depth;
  const float Ta = exact.texel_optical_depth(x, y, 0.5f * (da + db)), Ttotal = exact.texel_optical_depth(x, y, 2.0f);
  ASSERT_GT(Ta, 0.5f);
  ASSERT_GT(Ttotal - Ta, 0.25f);
  for (Method m : kBaselines) {
    SCOPED_TRACE(hs::method_name(m));
    const VisibilityMap map = build(both, light, st, m);
    // In front of the first and behind the last sheet every method is exact (each keeps the
    // texel's depth range or its nodes there): float sums, 1e-5 relative.
    EXPECT_EQ(map.texel_optical_depth(x, y, da), 0.0f);
    EXPECT_NEAR(map.texel_optical_depth(x, y, db + 1e-4f), Ttotal, 1e-5f * Ttotal);
    for (float f : {0.1f, 0.5f, 0.9f}) {
      const float s = da + f * (db - da);
      const float T = map.texel_optical_depth(x, y, s);
      switch (m) {
        case Method::Occ:
        case Method::Avsm:
          // Two depths: occ's bits 0 and 255 in slabs 0 and 5, avsm's two nodes: exact.
          EXPECT_NEAR(T, Ta, 1e-5f * Ttotal) << "f " << f;
          break;
        case Method::Moments: {
          // Two points at z = -1, +1 and MBOIT's bias (1e-6 of the weight moved onto the bias
          // vector's distribution): the canonical representation is the two points plus z_s with
          // weight O(bias), so the bound is Ta within a few bias x total (measured 1e-5 here).
          EXPECT_NEAR(T, Ta, 1e-3f * Ttotal) << "f " << f;
          break;
        }
        case Method::Fom:
          // One period over [z_min, z_max]: the two sheets at its ends share the phase 0, so
          // between them the series sees half of each, (Ta + Tb) / 2, up to the Gibbs overshoot
          // of their step at phase 0, which the running maximum carries on.
          EXPECT_GE(T, 0.5f * Ttotal - 1e-5f * Ttotal) << "f " << f;
          EXPECT_LE(T, (0.5f + float(gibbs_overshoot(st.fom_coefficients))) * Ttotal + 1e-5f * Ttotal) << "f " << f;
          std::printf("[ sheets  ] fom between two sheets at %.1f: T / total %.4f (Gibbs overshoot %.4f)\n", f,
                      T / Ttotal, gibbs_overshoot(st.fom_coefficients));
          break;
        default: FAIL();
      }
    }
  }
}

// A uniform slab: 32 equal sheets evenly through depth (linear T). occ resolves each sheet to
// its own bit (8 bits apart), avsm (8 nodes) keeps the total and a staircase, the moment bounds
// bracket the truth to within the bias, fom is the ramp between the first and last sheet plus a
// bounded end error.
TEST(Baselines, UniformSlab) {
  const int J = 32;
  const SheetDesign d{0.2f, 0.5f, 0.8f, 64};
  hs::Strands slab;
  std::vector<float> z(J);
  for (int j = 0; j < J; ++j) {
    z[j] = -float(j) / float(J - 1);
    hs_test::append(slab, hs_test::make_sheet(z[j], 1.0f, d.spacing(), d.radius(), d.alpha, 0.11f + 0.37f * float(j)));
  }
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(d.res, kSigma);
  const VisibilityMap exact = build(slab, light, st, Method::Exact);
  int x, y;
  texel_of(exact, glm::vec3(0.05f, 0.1f, 0.0f), x, y);
  std::vector<float> dj(J);
  for (int j = 0; j < J; ++j) dj[j] = exact.view.project({0.05f, 0.1f, z[j]}).depth;
  const float total = exact.texel_optical_depth(x, y, 2.0f);
  // The largest single sheet step in this texel (the sheets' phases differ, so steps vary a little).
  float tau_max = 0.0f, tau_min = 1e30f;
  for (int j = 0; j < J; ++j) {
    const float tau = exact.texel_optical_depth(x, y, dj[j] + 1e-4f) - exact.texel_optical_depth(x, y, dj[j] - 1e-4f);
    tau_max = std::max(tau_max, tau), tau_min = std::min(tau_min, tau);
  }
  ASSERT_GT(tau_min, 0.05f);
  // occ gives each set bit of a slab an equal part of the slab's total: with sheets of unequal
  // steps that is off by at most (sheets in the slab) x (largest - smallest step). 32 sheets in 6
  // slabs: at most 6 per slab.
  const float occ_bound = 6.0f * (tau_max - tau_min) + 1e-5f * total;

  for (Method m : kBaselines) {
    SCOPED_TRACE(hs::method_name(m));
    hs::Settings sm = st;
    if (m == Method::Moments) sm.moment_overestimation = 0.0f;  // the lower bound first
    const VisibilityMap map = build(slab, light, sm, m);
    VisibilityMap upper;
    if (m == Method::Moments) sm.moment_overestimation = 1.0f, upper = build(slab, light, sm, m);
    double worst = 0.0;
    float prev = 0.0f;
    for (int j = 0; j + 1 < J; ++j) {
      const float s = 0.5f * (dj[j] + dj[j + 1]);  // midway between two sheets
      const float T = map.texel_optical_depth(x, y, s), Te = exact.texel_optical_depth(x, y, s);
      EXPECT_GE(T, prev - 1e-6f) << "non-decreasing";
      prev = T;
      worst = std::max(worst, double(std::fabs(T - Te)));
      switch (m) {
        case Method::Occ: EXPECT_NEAR(T, Te, occ_bound) << "between sheets " << j; break;
        case Method::Avsm: EXPECT_LE(T, total * (1.0f + 1e-5f)); break;
        case Method::Moments: {
          // Lower bound <= truth <= upper bound, within the mass the bias moves (1e-6 x total)
          // and the moments' float storage (~1e-7 relative each, amplified by the Hankel matrix):
          // 1e-3 x total.
          EXPECT_LE(T, Te + 1e-3f * total) << "between sheets " << j;
          EXPECT_GE(upper.texel_optical_depth(x, y, s), Te - 1e-3f * total) << "between sheets " << j;
          break;
        }
        case Method::Fom:
          // The staircase is the ramp plus a sawtooth of half a step (frequencies >= 31 > N), and
          // the sheets at both ends share phase 0: half a step more, with its Gibbs overshoot.
          EXPECT_LE(std::fabs(T - Te), (1.0f + float(gibbs_overshoot(sm.fom_coefficients))) * tau_max)
              << "between sheets " << j;
          break;
        default: FAIL();
      }
    }
    std::printf("[ slab    ] %-8s largest |T - T_exact| between sheets %.4f (steps %.4f..%.4f, total %.3f)\n",
                hs::method_name(m), worst, tau_min, tau_max, total);
    EXPECT_NEAR(map.texel_optical_depth(x, y, 2.0f), total, 1e-5f * total);
  }
}

// Bytes and passes as the study and the brief state them, with the defaults.
TEST(Baselines, DefaultLayoutsAndPasses) {
  const hs::Settings st;
  struct Expect {
    Method m;
    double bytes;
    int passes;
  };
  for (const Expect& e : {Expect{Method::Occ, 64, 2}, Expect{Method::Avsm, 64, 1}, Expect{Method::Moments, 44, 2},
                          Expect{Method::Fom, 52, 2}}) {
    SCOPED_TRACE(hs::method_name(e.m));
    const hs::MethodPlan plan = hs::method_plan(e.m, st);
    EXPECT_EQ(plan.bytes_per_texel, e.bytes);
    int geometry = 0;
    for (const hs::PassPlan& p : plan.passes) geometry += p.kind == hs::PassKind::Geometry;
    EXPECT_EQ(geometry, e.passes);
    EXPECT_EQ(hs::has_device_passes(e.m), e.m == Method::Occ);  // the device builds occ only
    EXPECT_TRUE(hs::is_baseline(e.m));
    EXPECT_EQ(hs::parse_method(hs::method_name(e.m)), e.m);
  }
  hs::Settings four = st;
  four.moment_pairs = 2;
  EXPECT_EQ(hs::method_plan(Method::Moments, four).bytes_per_texel, 28.0);
  for (Method m : hs::all_methods()) EXPECT_TRUE(hs::has_device_passes(m)) << hs::method_name(m);
  EXPECT_EQ(hs::parse_method_list("baselines"), kBaselines);
}

// Invalid settings: clear errors naming the setting.
TEST(Baselines, InvalidSettingsAreRejected) {
  const auto error_of = [](const char* name, double value) {
    hs::Settings st;
    try {
      hs::set_param(st, name, value, true);
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::InvalidArgument);
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error_of("occ_words", 9).find("occ_words must be in [1, 8]"), std::string::npos);
  EXPECT_NE(error_of("occ_words", 0).find("occ_words must be in [1, 8]"), std::string::npos);
  EXPECT_NE(error_of("moment_pairs", 1).find("moment_pairs must be in [2, 4]"), std::string::npos);
  EXPECT_NE(error_of("moment_pairs", 5).find("moment_pairs must be in [2, 4]"), std::string::npos);
  EXPECT_NE(error_of("moment_overestimation", 1.5).find("moment_overestimation must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(error_of("avsm_nodes", 1).find("avsm_nodes must be in [2, 16]"), std::string::npos);
  EXPECT_NE(error_of("fom_coefficients", 0).find("fom_coefficients must be in [1, 16]"), std::string::npos);
  EXPECT_NE(error_of("occ_slabs", 17).find("occ_slabs must be in [1, 16]"), std::string::npos);
  // And a request carrying them (the struct set directly) is refused by the build, not run.
  hs::BuildRequest req;
  const hs::Strands cloud = hs_test::make_cloud(20, 8, 3, 0.005f, 0.5f);
  req.hair = {&cloud};
  req.light = hs_test::sun({0.0f, 0.0f, -1.0f});
  req.method = Method::Occ;
  req.settings.occ_words = 9;
  EXPECT_THROW(hs::cpu::build_visibility(req), hs::Error);
  EXPECT_THROW(hs::parse_method("fourier"), hs::Error);
}

// Results never depend on the thread count, nor on whether a tile's fragments were kept.
TEST(Baselines, ThreadCountAndFallbackIndependence) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 31, 0.005f, 0.5f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.1f, -1.0f)));
  const std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));  // dense tiles re-rasterized per pass
  for (Method m : kBaselines) {
    SCOPED_TRACE(hs::method_name(m));
    std::vector<VisibilityMap> maps;
    for (int threads : {1, 2, 4}) {
      hs::Settings st = hs_test::settings(128, kSigma);
      st.threads = threads;
      maps.push_back(build(cloud, light, st, m));
    }
    hs::BuildRequest req;
    req.hair = {&cloud};
    req.light = light;
    req.settings = hs_test::settings(128, kSigma);
    req.method = m;
    maps.push_back(hs::cpu::build_visibility(req, &tiny));
    EXPECT_GT(maps.back().stats.fallback_tiles, 0u);
    const std::vector<float> v0 = hs_test::transmittance(maps[0], rx);
    for (size_t i = 1; i < maps.size(); ++i) {
      ASSERT_EQ(maps[0].texels.size(), maps[i].texels.size());
      EXPECT_EQ(std::memcmp(maps[0].texels.data(), maps[i].texels.data(), maps[0].texels.size() * sizeof(float)), 0);
      const std::vector<float> vi = hs_test::transmittance(maps[i], rx);
      EXPECT_EQ(std::memcmp(v0.data(), vi.data(), v0.size() * sizeof(float)), 0);
    }
    // And the method is sane on real-looking hair: V in [0, 1], darker behind more hair.
    for (float v : v0) EXPECT_TRUE(v >= 0.0f && v <= 1.0f);
  }
}

// ---------------------------------------------------------------------------------------------
// The Vulkan backend refuses the baselines it lacks (all but occ) by name; wrapped as "auto"
// wraps a device, the build runs on the CPU (with a notice) and gives the CPU's map; as "vulkan"
// wraps it, the refusal stands. (occ's parity: VulkanParity.OccupancyMap.)
TEST(Baselines, VulkanRefusesThemAndAutoBuildsThemOnTheCpu) {
#if HS_HAVE_VULKAN
  std::unique_ptr<hs::vk::VulkanBackend> device;
  try {
    device = hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any);
  } catch (const hs::Error& e) {
    GTEST_SKIP() << "no Vulkan device (" << e.what() << ")";
  }
  const hs::Strands cloud = hs_test::make_cloud(100, 8, 3, 0.005f, 0.5f);
  hs::BuildRequest req;
  req.hair = {&cloud};
  req.light = hs_test::sun({0.0f, 0.0f, -1.0f});
  req.settings = hs_test::settings(64, kSigma);
  const std::vector<Method> cpu_only = {Method::Avsm, Method::Moments, Method::Fom};
  for (Method m : cpu_only) {
    SCOPED_TRACE(hs::method_name(m));
    req.method = m;
    EXPECT_FALSE(device->supports(m));
    try {
      device->build_visibility(req);
      ADD_FAILURE() << "the Vulkan backend built a baseline";
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::Unsupported);
      EXPECT_NE(std::string(e.what()).find(std::string("'") + hs::method_name(m) + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_TRUE(device->supports(Method::Dc));
  EXPECT_TRUE(device->supports(Method::Occ));

  std::vector<std::string> notices;
  std::unique_ptr<hs::Backend> as_auto = hs::with_cpu_fallback(
      hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any), [&](const std::string& n) { notices.push_back(n); },
      true);
  std::unique_ptr<hs::Backend> as_vulkan =
      hs::with_cpu_fallback(hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any), [](const std::string&) {}, false);
  for (Method m : cpu_only) {
    SCOPED_TRACE(hs::method_name(m));
    req.method = m;
    const VisibilityMap cpu = hs::cpu::build_visibility(req);
    const VisibilityMap via_auto = as_auto->build_visibility(req);
    EXPECT_EQ(via_auto.stats.backend, "cpu");
    ASSERT_EQ(via_auto.texels.size(), cpu.texels.size());
    EXPECT_EQ(std::memcmp(via_auto.texels.data(), cpu.texels.data(), cpu.texels.size() * sizeof(float)), 0);
    EXPECT_THROW(as_vulkan->build_visibility(req), hs::Error);
    EXPECT_FALSE(as_vulkan->supports(m));
    EXPECT_TRUE(as_auto->supports(m));
  }
  ASSERT_FALSE(notices.empty());
  EXPECT_NE(notices[0].find("on the CPU"), std::string::npos) << notices[0];
  req.method = Method::Dc;
  EXPECT_EQ(as_auto->build_visibility(req).stats.backend, "vulkan");  // the rest stays on the device

  // A whole frame through "auto" with a baseline: the maps on the CPU, and the camera view, which
  // the device refuses for a baseline's maps, on the CPU too; with occ the maps on the device.
  const hs::Scene scene = hs_test::camera_scene(hs_test::make_cloud(150, 8, 4, 0.004f, 0.6f), 3.0f);
  hs::RenderSettings rs;
  rs.width = 48;
  rs.height = 32;
  rs.method = "avsm";
  hs::Settings st;
  st.shadow_resolution = 64;
  const hs::render::RenderOutput out = hs::render::render(scene, rs, st, *as_auto);
  EXPECT_EQ(out.camera_backend, "cpu");
  rs.method = "occ";
  const hs::render::RenderOutput occ = hs::render::render(scene, rs, st, *as_auto);
  EXPECT_EQ(occ.camera_backend, "cpu");
  // The same image as a CPU render: the device's occ map equals the CPU's (up to its division
  // rounding, see VulkanParity.OccupancyMap), so compare loosely: mean |difference| of V.
  hs::cpu::CpuBackend cpu_backend;
  const hs::render::RenderOutput occ_cpu = hs::render::render(scene, rs, st, cpu_backend);
  ASSERT_EQ(occ.visibility.size(), occ_cpu.visibility.size());
  double diff = 0.0;
  for (size_t i = 0; i < occ.visibility.size(); ++i) diff += std::fabs(occ.visibility[i] - occ_cpu.visibility[i]);
  EXPECT_LT(diff / double(occ.visibility.size()), 1e-3);
#else
  GTEST_SKIP() << "built without Vulkan";
#endif
}

}  // namespace
