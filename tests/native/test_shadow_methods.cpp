// Every shadow method against cases with known answers: sheets of parallel strands (whose optical
// depth has a closed form), separated sheets (one cluster each), a uniform slab (exponential
// falloff), Gaussian mixtures along a ray (the paper's Figure 5), perspective lights and thread
// counts. Every tolerance says where its number comes from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <vector>

#include <glm/vec3.hpp>

#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/cpu_backend.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_program.h"
#include "shadow/method.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;
using hs::VisibilityMap;
using hs_test::build;

constexpr float kSigma = 1.0f;  // kernel_width of every test here, in texels

// The methods that store an optical-depth function (all but the plain depth map).
const std::vector<Method> kTransmittanceMethods = {Method::Dc,      Method::DcFused, Method::Exact,
                                                   Method::Uniform, Method::Osm,     Method::Dom};

// Texel of the map under world point p.
void texel_of(const VisibilityMap& map, const glm::vec3& p, int& x, int& y) {
  const hs::LightSample ls = map.view.project(p);
  x = int(std::floor(ls.x));
  y = int(std::floor(ls.y));
}

// Bit-identical arrays (memcmp; empty arrays compare equal without touching their data).
template <class T, class A>
bool same_bits(const std::vector<T, A>& a, const std::vector<T, A>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

const float* texel_data(const VisibilityMap& map, int x, int y) {
  return map.texels.data() + (size_t(y) * size_t(map.resolution) + size_t(x)) * size_t(map.stride);
}

// Bounds for a sheet's per-texel optical depth against sheet_optical_depth():
//  - the 3-sigma cut makes the strand sum differ from the integral by at most one cut-edge
//    fragment per side (2 J);
//  - the rasterizer's Gaussian CDF table interpolates within 3e-6 (texel_math_shared.h), two lookups
//    per fragment, about (2 cut / p) fragments per texel, each b = a / (1 - a) sensitive;
//  - float accumulation of those fragments: n * 2^-24 relative;
//  - texel::optical_weight's polynomial -ln(1 - a): 5e-7 relative (texel_math_shared.h).
double sheet_tolerance(double alpha, double w, double p, double sigma, double T) {
  const double cut = 0.5 * w + 3.0 * sigma;
  const double n_frag = 2.0 * cut / p + 2.0;
  const double a_max = alpha * std::erf(0.5 * w / (std::sqrt(2.0) * sigma));
  return 2.0 * hs_test::sheet_cut_jump(alpha, w, sigma) + n_frag * alpha * 2.0 * 3e-6 / (1.0 - a_max) +
         n_frag * 6e-8 * T + 5e-7 * T;
}

// A sheet designed in texel units: strands of projected width w_texels every p_texels, for a map
// of `res` texels over a sheet of half-size 1 (window 2 * 1.06 wide, LightView's 3% margin).
struct SheetDesign {
  float alpha, w_texels, p_texels;
  int res;
  float scale() const { return float(res) / (2.0f * 1.06f); }  // texels per world unit (expected)
  float radius() const { return 0.5f * w_texels / scale(); }
  float spacing() const { return p_texels / scale(); }
};

// ---------------------------------------------------------------------------------------------
// One sheet perpendicular to a sun: V = 1 in front; behind, V = prod (1 - a) = exp(-T) with T
// from the closed form, for every method; the depth map gives 0 behind where its core covers.
TEST(ShadowMethods, SingleSheetFrontAndBehind) {
  // w = 0.5 texel, one strand every 0.1 texel (10 per texel, so the coverage of a sigma = 1
  // prefilter is uniform: the Poisson ripple is ~exp(-2 pi^2 (sigma/p)^2), nothing), opacity 0.2:
  // T ~ alpha w / p = 1 plus the -ln(1-a) non-linearity (about 1.4%, which the closed form has).
  const SheetDesign d{0.2f, 0.5f, 0.1f, 64};
  const hs::Strands sheet = hs_test::make_sheet(0.0f, 1.0f, d.spacing(), d.radius(), d.alpha, 0.37f);
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(d.res, kSigma);

  const VisibilityMap exact = build(sheet, light, st, Method::Exact);
  const float scale = exact.view.texels_per_unit(1.0f);
  ASSERT_NEAR(scale, d.scale(), 1e-3f * d.scale());  // the window fit is what the design assumed
  const double w = 2.0 * d.radius() * scale, p = d.spacing() * scale;
  const double T_model = hs_test::sheet_optical_depth(d.alpha, w, p, kSigma);
  const double tolT = sheet_tolerance(d.alpha, w, p, kSigma, T_model);
  const double V_model = std::exp(-T_model);
  ASSERT_GT(T_model, 0.9);
  ASSERT_LT(T_model, 1.2);
  ASSERT_LT(tolT, 1e-3);  // the bound is tight enough to mean something

  // Receivers: a 9 x 9 grid over the middle half of the sheet, a quarter of the fitted depth
  // range in front of and behind it (normalised depth ~0.25 and ~0.75), and far behind.
  const float quarter = 0.25f * (exact.view.far_z() - exact.view.near_z());
  std::vector<glm::vec3> front, behind, far_behind;
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 9; ++j) {
      const float x = -0.5f + 0.125f * float(i), y = -0.5f + 0.125f * float(j);
      front.emplace_back(x, y, quarter);
      behind.emplace_back(x, y, -quarter);
      far_behind.emplace_back(x, y, -0.5f);
    }
  const float d_front = exact.view.project(front[0]).depth, d_behind = exact.view.project(behind[0]).depth;
  ASSERT_GT(d_front, 0.1f);
  ASSERT_LT(d_front, 0.4f);
  ASSERT_GT(d_behind, 0.6f);
  ASSERT_LT(d_behind, 0.9f);

  // The exact reference against the closed form, texel by texel under the receivers.
  double worst = 0.0;
  for (const glm::vec3& r : behind) {
    int x, y;
    texel_of(exact, r, x, y);
    EXPECT_NEAR(exact.texel_optical_depth(x, y, 2.0f), T_model, tolT) << "texel " << x << "," << y;
    worst = std::max(worst, std::fabs(exact.texel_optical_depth(x, y, 2.0f) - T_model));
  }
  std::printf("[ sheet   ] T_model %.5f (alpha w / p = %.5f), tolerance %.2e, worst texel off by %.2e\n",
              T_model, d.alpha * w / p, tolT, worst);

  const std::vector<float> V_exact = hs_test::transmittance(exact, behind);
  for (Method m : kTransmittanceMethods) {
    SCOPED_TRACE(hs::method_name(m));
    const VisibilityMap map = m == Method::Exact ? exact : build(sheet, light, st, m);
    const std::vector<float> vf = hs_test::transmittance(map, front);
    const std::vector<float> vb = hs_test::transmittance(map, behind);
    const std::vector<float> vfar = hs_test::transmittance(map, far_behind);
    for (size_t i = 0; i < front.size(); ++i) {
      // In front: T = 0 in all four texels; the bilinear weights sum to 1 within float rounding.
      EXPECT_NEAR(vf[i], 1.0f, 1e-6f);
      // Behind: exp(-T) with T within tolT, so V within V (e^tolT - 1); 1e-6 for the bilinear sum.
      EXPECT_NEAR(vb[i], V_model, V_model * std::expm1(tolT) + 1e-6);
      EXPECT_NEAR(vfar[i], V_model, V_model * std::expm1(tolT) + 1e-6);
      // Against the exact reference on the same fragments: only the summation differs (float in
      // a different order vs a double prefix sum, ~60 terms): 1e-5 relative in T.
      EXPECT_NEAR(vb[i], V_exact[i], 1e-5f * V_exact[i] + 1e-6f);
    }
  }

  // The plain depth map: every texel holds a strand core (one every 0.1 texel), so behind is
  // fully shadowed (exactly 0: every texel's T is infinite) and in front fully lit (1 up to the
  // float rounding of the bilinear weights' sum).
  const VisibilityMap depth = build(sheet, light, st, Method::Depth);
  for (float v : hs_test::transmittance(depth, front)) EXPECT_NEAR(v, 1.0f, 1e-6f);
  for (float v : hs_test::transmittance(depth, behind)) EXPECT_EQ(v, 0.0f);
  for (float v : hs_test::transmittance(depth, far_behind)) EXPECT_EQ(v, 0.0f);
}

// ---------------------------------------------------------------------------------------------
// K = 4 sheets at distinct depths, each with its own optical depth T_k.
struct Sheets {
  std::vector<hs::Strands> sheets;
  std::vector<float> z;
  hs::Strands all;
};

Sheets make_sheets(const SheetDesign& base, const std::vector<float>& z, const std::vector<float>& T_target) {
  Sheets s;
  s.z = z;
  for (size_t k = 0; k < z.size(); ++k) {
    // T ~ alpha w / p: pick the spacing per sheet; phases differ so no two sheets line up.
    SheetDesign d = base;
    d.p_texels = base.alpha * base.w_texels / T_target[k];
    s.sheets.push_back(
        hs_test::make_sheet(z[k], 1.0f, d.spacing(), d.radius(), d.alpha, 0.13f + 0.29f * float(k)));
    hs_test::append(s.all, s.sheets.back());
  }
  return s;
}

TEST(ShadowMethods, SeparatedSheetsOneClusterEach) {
  const SheetDesign base{0.2f, 0.5f, 0.1f, 64};
  const std::vector<float> T_target = {0.3f, 0.6f, 0.2f, 0.45f};
  const Sheets s = make_sheets(base, {0.0f, -0.25f, -0.5f, -0.75f}, T_target);
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(base.res, kSigma);
  ASSERT_EQ(st.clusters, 4);
  ASSERT_EQ(st.uniform_bins, 8);  // the paper's uniform-8 comparison
  const VisibilityMap exact = build(s.all, light, st, Method::Exact);
  const VisibilityMap dc = build(s.all, light, st, Method::Dc);
  const VisibilityMap fused = build(s.all, light, st, Method::DcFused);
  const VisibilityMap uniform = build(s.all, light, st, Method::Uniform);

  const int K = 4;
  for (const glm::vec3 where :
       {glm::vec3(0.0f), glm::vec3(0.31f, -0.42f, 0.0f), glm::vec3(-0.47f, 0.18f, 0.0f)}) {
    int x, y;
    texel_of(dc, where, x, y);
    SCOPED_TRACE("texel " + std::to_string(x) + "," + std::to_string(y));
    std::vector<float> depth(K), step(K);
    for (int k = 0; k < K; ++k) {
      depth[k] = dc.view.project({where.x, where.y, s.z[k]}).depth;
      // The sheet's optical depth as the exact reference sees it: the jump of T across it.
      step[k] = exact.texel_optical_depth(x, y, depth[k] + 1e-4f) -
                exact.texel_optical_depth(x, y, depth[k] - 1e-4f);
      // And as the closed form predicts (the same bound as the single sheet).
      const double scale = exact.view.texels_per_unit(1.0f);
      const double w = 2.0 * s.sheets[k].radius[0] * scale;
      const double p = double(s.sheets[k].points[2].y - s.sheets[k].points[0].y) * scale;
      const double T = hs_test::sheet_optical_depth(base.alpha, w, p, kSigma);
      EXPECT_NEAR(step[k], T, sheet_tolerance(base.alpha, w, p, kSigma, T)) << "sheet " << k;
    }
    for (const VisibilityMap* map : {&dc, &fused}) {
      SCOPED_TRACE(hs::method_name(map->method));
      const float* t = texel_data(*map, x, y);
      const float *L = t, *R = t + K, *B = t + 2 * K;
      for (int k = 0; k < K; ++k) {
        // Sheet k lies in bin k and in no other: the clusters found the sheets. (1e-6 of slack:
        // the bin edges are float means and spreads of identical depths.)
        for (int j = 0; j < K; ++j) {
          const bool inside = depth[k] >= L[j] - 1e-6f && depth[k] <= R[j] + 1e-6f;
          EXPECT_EQ(inside, j == k) << "sheet " << k << " vs bin " << j << " [" << L[j] << ", " << R[j]
                                    << "]";
        }
        // The bin's total is the sheet's optical depth: float sum vs double prefix sum of the
        // same ~60 b values, 1e-5 relative.
        EXPECT_NEAR(B[k], step[k], 1e-5f * step[k]) << "bin " << k;
      }
    }

    // T(s) over the whole range, except within 1e-4 of a sheet (where exact switches at d < s and
    // the bins at s > L): dc is a staircase on the sheets like exact; uniform-8 ramps each sheet's
    // step across a bin of width (z_max - z_min) / 8.
    double err_dc = 0.0, err_fused = 0.0, err_uniform = 0.0, max_dc = 0.0;
    int n = 0;
    for (int i = 0; i <= 2000; ++i) {
      const float sd = depth[0] - 0.01f + (depth[K - 1] - depth[0] + 0.02f) * float(i) / 2000.0f;
      bool near_sheet = false;
      for (float dk : depth) near_sheet = near_sheet || std::fabs(sd - dk) < 1e-4f;
      if (near_sheet) continue;
      const double ve = std::exp(-exact.texel_optical_depth(x, y, sd));
      const double e_dc = std::fabs(std::exp(-dc.texel_optical_depth(x, y, sd)) - ve);
      err_dc += e_dc;
      max_dc = std::max(max_dc, e_dc);
      err_fused += std::fabs(std::exp(-fused.texel_optical_depth(x, y, sd)) - ve);
      err_uniform += std::fabs(std::exp(-uniform.texel_optical_depth(x, y, sd)) - ve);
      ++n;
    }
    err_dc /= n, err_fused /= n, err_uniform /= n;
    std::printf("[ sheets  ] texel %d,%d mean |V - V_exact|: dc %.2e  dc-fused %.2e  uniform-8 %.2e\n", x, y,
                err_dc, err_fused, err_uniform);
    // dc: only the float sums differ (1e-5 relative in T, so in V).
    EXPECT_LT(max_dc, 1e-5);
    EXPECT_LT(err_fused, 1e-5);
    // uniform-8 smears every sheet over an eighth of the range: with steps of 0.2..0.6 that is an
    // error of several percent of V on average, measurably wrong...
    EXPECT_GT(err_uniform, 0.01);
    // ...and two orders of magnitude worse than dc.
    EXPECT_LT(err_dc, 0.01 * err_uniform);
  }

  // Through the public lookup (bias, bilinear): V between the sheets is the product of the
  // sheets above. Texels see the same sheets, so dc matches exact to float rounding.
  std::vector<glm::vec3> between;
  for (int k = 0; k < K; ++k) between.emplace_back(0.05f, -0.1f, s.z[k] - 0.125f);
  const std::vector<float> ve = hs_test::transmittance(exact, between),
                           vd = hs_test::transmittance(dc, between);
  for (int k = 0; k < K; ++k) EXPECT_NEAR(vd[k], ve[k], 1e-5f * ve[k] + 1e-6f) << "below sheet " << k;
  for (int k = 1; k < K; ++k) EXPECT_LT(ve[k], ve[k - 1]);  // each sheet darkens
}

// K = 8 works: 8 sheets, 8 clusters, one each, for dc and dc-fused.
TEST(ShadowMethods, EightClustersFindEightSheets) {
  const SheetDesign base{0.2f, 0.5f, 0.1f, 32};
  std::vector<float> z, T_target;
  for (int k = 0; k < 8; ++k) z.push_back(-0.2f * float(k)), T_target.push_back(0.15f + 0.05f * float(k % 3));
  const Sheets s = make_sheets(base, z, T_target);
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  hs::Settings st = hs_test::settings(base.res, kSigma);
  st.clusters = 8;
  const VisibilityMap exact = build(s.all, light, st, Method::Exact);
  for (Method m : {Method::Dc, Method::DcFused}) {
    SCOPED_TRACE(hs::method_name(m));
    const VisibilityMap map = build(s.all, light, st, m);
    ASSERT_EQ(map.layers, 8);
    ASSERT_EQ(map.stride, 24);
    int x, y;
    texel_of(map, glm::vec3(0.1f, 0.05f, 0.0f), x, y);
    const float* t = texel_data(map, x, y);
    for (int k = 0; k < 8; ++k) {
      const float dk = map.view.project({0.1f, 0.05f, z[k]}).depth;
      const float step =
          exact.texel_optical_depth(x, y, dk + 1e-4f) - exact.texel_optical_depth(x, y, dk - 1e-4f);
      // Same slack as with 4 sheets: float means of identical depths, float sums of the same b.
      EXPECT_GE(dk, t[k] - 1e-6f) << "sheet " << k;
      EXPECT_LE(dk, t[8 + k] + 1e-6f) << "sheet " << k;
      EXPECT_NEAR(t[16 + k], step, 1e-5f * step) << "sheet " << k;
    }
    std::vector<glm::vec3> between;
    for (int k = 0; k < 8; ++k) between.emplace_back(0.1f, 0.05f, z[k] - 0.1f);
    const std::vector<float> ve = hs_test::transmittance(exact, between),
                             vm = hs_test::transmittance(map, between);
    for (int k = 0; k < 8; ++k) EXPECT_NEAR(vm[k], ve[k], 1e-5f * ve[k] + 1e-6f) << "below sheet " << k;
  }
}

// ---------------------------------------------------------------------------------------------
// A uniform slab: 32 equal sheets evenly through depth. The exact T(s) rises by the same tau at
// each sheet, so ln V is linear in depth with slope -tau / (layer spacing in normalised depth);
// dc (4 clusters of 8 layers, bins tiling the slab) approximates the staircase by its ramps.
TEST(ShadowMethods, UniformSlabFallsExponentially) {
  const int J = 32;
  // tau ~ alpha w / p = 0.2 * 0.5 / 0.8 = 0.125 per layer, T_total ~ 4 (V ~ 0.02 at the back).
  // p = 0.8 texel is still dense for sigma = 1 (Poisson ripple ~exp(-2 pi^2 / 0.64) = 4e-14).
  const SheetDesign d{0.2f, 0.5f, 0.8f, 64};
  hs::Strands slab;
  std::vector<float> z(J);
  for (int j = 0; j < J; ++j) {
    z[j] = -float(j) / float(J - 1);
    hs_test::append(slab, hs_test::make_sheet(z[j], 1.0f, d.spacing(), d.radius(), d.alpha,
                                              float(std::fmod(0.5 + 0.618034 * j, 1.0))));
  }
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(d.res, kSigma);
  const VisibilityMap exact = build(slab, light, st, Method::Exact);
  const VisibilityMap dc = build(slab, light, st, Method::Dc);
  const double scale = exact.view.texels_per_unit(1.0f);
  const double w = 2.0 * d.radius() * scale, p = d.spacing() * scale;
  const double tau = hs_test::sheet_optical_depth(d.alpha, w, p, kSigma);
  const double tol_layer = sheet_tolerance(d.alpha, w, p, kSigma, tau);

  for (const glm::vec3 where :
       {glm::vec3(0.0f), glm::vec3(0.23f, 0.41f, 0.0f), glm::vec3(-0.38f, -0.12f, 0.0f)}) {
    int x, y;
    texel_of(exact, where, x, y);
    SCOPED_TRACE("texel " + std::to_string(x) + "," + std::to_string(y));
    std::vector<float> dep(J);
    for (int j = 0; j < J; ++j) dep[j] = exact.view.project({where.x, where.y, z[j]}).depth;
    const double spacing = (dep[J - 1] - dep[0]) / double(J - 1);

    // Exact at the midpoints between layers: (j + 1) tau, each layer within the one-sheet bound.
    std::vector<double> s_mid, lnV;
    for (int j = 0; j + 1 < J; ++j) {
      const float sm = 0.5f * (dep[j] + dep[j + 1]);
      const double T = exact.texel_optical_depth(x, y, sm);
      EXPECT_NEAR(T, (j + 1) * tau, (j + 1) * tol_layer) << "after layer " << j;
      s_mid.push_back(sm);
      lnV.push_back(-T);
    }
    // ln V linear in s: least-squares slope -tau / spacing. Each layer's weight is within
    // tol_layer / tau (0.4%) of tau; 1% leaves room for the least-squares weighting of those.
    const double sm_mean = std::accumulate(s_mid.begin(), s_mid.end(), 0.0) / s_mid.size();
    const double lv_mean = std::accumulate(lnV.begin(), lnV.end(), 0.0) / lnV.size();
    double sxy = 0.0, sxx = 0.0;
    for (size_t i = 0; i < s_mid.size(); ++i)
      sxy += (s_mid[i] - sm_mean) * (lnV[i] - lv_mean), sxx += (s_mid[i] - sm_mean) * (s_mid[i] - sm_mean);
    const double slope = sxy / sxx, expected = -tau / spacing;
    EXPECT_NEAR(slope, expected, 0.01 * std::fabs(expected));
    double max_residual = 0.0;
    for (size_t i = 0; i < s_mid.size(); ++i)
      max_residual = std::max(max_residual, std::fabs(lnV[i] - (lv_mean + slope * (s_mid[i] - sm_mean))));
    EXPECT_LT(max_residual, 0.05 * tau);  // straight to a twentieth of one layer

    // dc: 4 clusters of 8 layers; each bin spans its layers +- ~0.47 layer spacings (sqrt(3)
    // sigma of 8 discrete layers), clipped to [z_min, z_max]. A ramp against a staircase of
    // steps tau is off by at most one step anywhere (worst just behind the first layer and just
    // in front of the last, where the clipped ramp has barely started or not quite finished);
    // 5% more covers the per-layer weight spread (0.4%) and the bin-edge rounding. On average
    // over s it is about a quarter step.
    double max_err = 0.0, mean_err = 0.0;
    int n = 0;
    for (int i = 0; i <= 4000; ++i) {
      const float sd = dep[0] + (dep[J - 1] - dep[0]) * float(i) / 4000.0f;
      const double e = std::fabs(dc.texel_optical_depth(x, y, sd) - exact.texel_optical_depth(x, y, sd));
      max_err = std::max(max_err, e);
      mean_err += e;
      ++n;
    }
    mean_err /= n;
    std::printf("[ slab    ] tau %.4f  dc |T - T_exact|: max %.4f (%.2f tau)  mean %.4f (%.2f tau)\n", tau,
                max_err, max_err / tau, mean_err, mean_err / tau);
    EXPECT_LE(max_err, 1.05 * tau);
    EXPECT_LE(mean_err, 0.35 * tau);
    // And dc's T at the back is the slab's total.
    EXPECT_NEAR(dc.texel_optical_depth(x, y, 2.0f), exact.texel_optical_depth(x, y, 2.0f),
                1e-4 * exact.texel_optical_depth(x, y, 2.0f));
  }
}

// ---------------------------------------------------------------------------------------------
// The total (s beyond all hair) is exact for every method that sums b: the same b values, added
// in a different order in float. Checked on every covered texel of a cloud of curly strands.
TEST(ShadowMethods, TotalBehindAllHairIsExact) {
  const hs::Strands cloud = hs_test::make_cloud(600, 16, 7, 0.004f, 0.6f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.3f, -0.2f, -1.0f)));
  const hs::Settings st = hs_test::settings(96, kSigma);
  const VisibilityMap exact = build(cloud, light, st, Method::Exact);
  int covered = 0;
  double max_rel = 0.0;
  for (Method m : {Method::Dc, Method::DcFused, Method::Uniform, Method::Osm, Method::Dom}) {
    SCOPED_TRACE(hs::method_name(m));
    const VisibilityMap map = build(cloud, light, st, m);
    covered = 0;
    for (int y = 0; y < st.shadow_resolution; ++y)
      for (int x = 0; x < st.shadow_resolution; ++x) {
        const float Te = exact.texel_optical_depth(x, y, 2.0f);
        const float Tm = map.texel_optical_depth(x, y, 2.0f);
        if (Te > 0.0f) ++covered;
        // A float sum of n positive terms is within n 2^-24 of the exact sum (relative); texels
        // here hold up to a few hundred fragments, so 1e-4 relative (plus 1e-7 for T ~ 0).
        ASSERT_NEAR(Tm, Te, 1e-4f * Te + 1e-7f) << "texel " << x << "," << y;
        if (Te > 1e-3f) max_rel = std::max(max_rel, double(std::fabs(Tm - Te) / Te));
      }
  }
  std::printf("[ totals  ] %d covered texels, max relative total error %.2e\n", covered, max_rel);
  EXPECT_GT(covered, st.shadow_resolution * st.shadow_resolution / 4);  // the test saw hair
}

// ---------------------------------------------------------------------------------------------
// Gaussian mixtures along one ray (the paper's Figure 5), through the per-texel math itself.
struct Frag {
  float d, b;
};

// The dc passes of cpu_backend.cpp on one texel's fragments, in arrival order, with the pure
// functions of shaders/texel_math_shared.h. Fills L, R, B (K each, zeros for dropped clusters).
void dc_texel(const std::vector<Frag>& f, int K, float init_scale, float* L, float* R, float* B) {
  float z_min = 2.0f, z_max = -1.0f;
  for (const Frag& g : f) z_min = std::min(z_min, g.d), z_max = std::max(z_max, g.d);
  float c[hs::texel::kMaxK], W[hs::texel::kMaxK] = {}, M[hs::texel::kMaxK] = {};
  for (int k = 0; k < K; ++k) c[k] = hs::texel::initial_centre(k, K, z_min, z_max, init_scale);
  for (const Frag& g : f) {
    const int k = hs::texel::nearest_centre(c, K, g.d);
    W[k] += g.b;
    M[k] += g.b * g.d;
  }
  float mu[hs::texel::kMaxK];
  const int n = hs::texel::cluster_means(W, M, K, mu);
  float W2[hs::texel::kMaxK] = {}, S[hs::texel::kMaxK] = {};
  for (const Frag& g : f) {
    const int k = hs::texel::nearest_centre(mu, n, g.d);
    const float r = g.d - mu[k];
    W2[k] += g.b;
    S[k] += g.b * r * r;
  }
  float sigma[hs::texel::kMaxK];
  for (int k = 0; k < n; ++k) sigma[k] = W2[k] > 0.0f ? std::sqrt(S[k] / W2[k]) : 0.0f;
  std::fill(L, L + K, 0.0f), std::fill(R, R + K, 0.0f), std::fill(B, B + K, 0.0f);
  if (n == 0) return;
  hs::texel::cluster_bins(mu, sigma, n, z_min, z_max, L, R);
  for (const Frag& g : f) B[hs::texel::histogram_bin(L, R, mu, n, g.d)] += g.b;
}

void uniform_texel(const std::vector<Frag>& f, int N, float& lo, float& hi, float* B) {
  lo = 2.0f, hi = -1.0f;
  for (const Frag& g : f) lo = std::min(lo, g.d), hi = std::max(hi, g.d);
  std::fill(B, B + N, 0.0f);
  for (const Frag& g : f) B[hs::texel::uniform_bin(lo, hi, N, g.d)] += g.b;
}

// The pure-function passes above are the backend's passes: on every texel of a real build they
// give the stored (L, R, B) and (z_min, z_max, B) bit for bit. This is what lets the mixture
// test below speak for the library.
TEST(ShadowMethods, TexelMathReproducesBackend) {
  const hs::Strands cloud = hs_test::make_cloud(300, 12, 11, 0.006f, 0.5f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(-0.2f, 0.5f, -1.0f)));
  const hs::Settings st = hs_test::settings(48, kSigma);
  const VisibilityMap dc = build(cloud, light, st, Method::Dc);
  const VisibilityMap uni = build(cloud, light, st, Method::Uniform);
  const hs::cpu::SegmentRaster raster({&cloud}, dc.view, st, uint64_t(1) << 30);
  std::vector<std::vector<Frag>> per_texel(size_t(st.shadow_resolution) * st.shadow_resolution);
  for (uint32_t t = 0; t < raster.tile_count(); ++t)
    raster.rasterize_tile(t, [&](const hs::cpu::Fragment& f) {
      per_texel[f.texel].push_back({f.depth, f.b});
    });
  const int K = st.clusters, N = st.uniform_bins;
  int with_fragments = 0, multi_cluster = 0;
  for (size_t i = 0; i < per_texel.size(); ++i) {
    if (per_texel[i].empty()) continue;
    ++with_fragments;
    float L[8], R[8], B[8];
    dc_texel(per_texel[i], K, st.init_scale, L, R, B);
    const float* t = dc.texels.data() + i * size_t(dc.stride);
    for (int k = 0; k < K; ++k) {
      ASSERT_EQ(L[k], t[k]) << "texel " << i << " L" << k;
      ASSERT_EQ(R[k], t[K + k]) << "texel " << i << " R" << k;
      ASSERT_EQ(B[k], t[2 * K + k]) << "texel " << i << " B" << k;
    }
    multi_cluster += B[1] > 0.0f;
    float lo, hi, UB[256];
    uniform_texel(per_texel[i], N, lo, hi, UB);
    const float* u = uni.texels.data() + i * size_t(uni.stride);
    ASSERT_EQ(lo, u[0]) << "texel " << i;
    ASSERT_EQ(hi, u[1]) << "texel " << i;
    for (int j = 0; j < N; ++j) ASSERT_EQ(UB[j], u[2 + j]) << "texel " << i << " bin " << j;
  }
  EXPECT_GT(with_fragments, 500);
  EXPECT_GT(multi_cluster, 100);  // the comparison exercised real clustering, not one-cluster texels
}

double exact_T(const std::vector<Frag>& sorted, float s) {
  double T = 0.0;
  for (const Frag& g : sorted) {
    if (!(g.d < s)) break;
    T += g.b;
  }
  return T;
}

struct MixtureErrors {
  double dc = 0.0, uniform = 0.0;
  int dc_wins = 0, rays = 0;
};

// `rays` rays, each with Q Gaussian clusters of fragments (means in [0.05, 0.95], sigma in
// [0.005, 0.03], random weights), 256 fragments with b averaging 3/256 (T_total ~ 3). Error is the
// mean |V - V_exact| over 400 depths evenly over [z_min, z_max].
MixtureErrors mixture_errors(int Q, int K, int rays, uint64_t seed) {
  hs_test::Rng rng(seed);
  MixtureErrors e;
  const int n_frag = 256, n_s = 400;
  for (int r = 0; r < rays; ++r) {
    std::vector<double> mean(Q), sd(Q), weight(Q);
    double wsum = 0.0;
    for (int q = 0; q < Q; ++q) {
      mean[q] = rng.uniform(0.05, 0.95), sd[q] = rng.uniform(0.005, 0.03), weight[q] = rng.uniform(0.5, 1.5);
      wsum += weight[q];
    }
    std::vector<Frag> f(n_frag);
    for (Frag& g : f) {
      double u = rng.uniform() * wsum;
      int q = 0;
      while (q + 1 < Q && u >= weight[q]) u -= weight[q], ++q;
      g.d = float(std::min(1.0, std::max(0.0, mean[q] + sd[q] * rng.normal())));
      g.b = float(3.0 / n_frag * rng.uniform(0.5, 1.5));
    }
    float L[8], R[8], B[8], lo, hi, UB[16];
    dc_texel(f, K, 1.0f, L, R, B);
    uniform_texel(f, 2 * K, lo, hi, UB);
    std::vector<Frag> sorted = f;
    std::sort(sorted.begin(), sorted.end(), [](const Frag& a, const Frag& b) { return a.d < b.d; });
    double err_dc = 0.0, err_uni = 0.0;
    for (int i = 0; i < n_s; ++i) {
      const float s = lo + (hi - lo) * (float(i) + 0.5f) / float(n_s);
      const double ve = std::exp(-exact_T(sorted, s));
      err_dc += std::fabs(std::exp(-hs::texel::optical_depth_bins(L, R, B, K, s)) - ve);
      err_uni += std::fabs(std::exp(-hs::texel::optical_depth_uniform(lo, hi, UB, 2 * K, s)) - ve);
    }
    e.dc += err_dc / n_s, e.uniform += err_uni / n_s;
    e.dc_wins += err_dc < err_uni;
    ++e.rays;
  }
  e.dc /= rays, e.uniform /= rays;
  return e;
}

TEST(ShadowMethods, GaussianMixturesAlongARay) {
  const int K = 4, rays = 300;
  // Q = K: one Gaussian per cluster. The paper: 4-means beats the uniform 8-bin histogram.
  const MixtureErrors q4 = mixture_errors(4, K, rays, 101);
  // Q = 2K, 4K: more modes than clusters. The paper: it degrades.
  const MixtureErrors q8 = mixture_errors(8, K, rays, 202);
  const MixtureErrors q16 = mixture_errors(16, K, rays, 303);
  // Q = 1 and 2: fewer modes than clusters (dc has clusters to spare).
  const MixtureErrors q2 = mixture_errors(2, K, rays, 404);
  for (const auto& [Q, e] : {std::pair<int, MixtureErrors>{2, q2}, {4, q4}, {8, q8}, {16, q16}})
    std::printf(
        "[ mixture ] Q = %2d, K = 4: mean |V - V_exact| dc %.4f  uniform-8 %.4f  (dc better on %d of %d "
        "rays)\n",
        Q, e.dc, e.uniform, e.dc_wins, e.rays);
  // Q = K: dc beats uniform-8 on average, and on most rays.
  EXPECT_LT(q4.dc, q4.uniform);
  EXPECT_GT(q4.dc_wins, rays / 2);
  EXPECT_LT(q2.dc, q2.uniform);
  // Q > K degrades dc: its error at Q = 2K and 4K is well above (here ~1.5x) its Q = K error...
  EXPECT_GT(q8.dc, 1.2 * q4.dc);
  EXPECT_GT(q16.dc, 1.2 * q4.dc);
  // ...but boundedly: at most twice its Q = K error, and no worse than uniform-8 by more than a
  // quarter (at Q = 4K the two are about even: four clusters cannot resolve sixteen modes, and
  // eight uniform bins cannot either).
  EXPECT_LT(q8.dc, 2.0 * q4.dc);
  EXPECT_LT(q16.dc, 2.0 * q4.dc);
  EXPECT_LT(q8.dc, 1.25 * q8.uniform);
  EXPECT_LT(q16.dc, 1.25 * q16.uniform);
}

// ---------------------------------------------------------------------------------------------
// dc-fused against dc: the same model with the spread taken about the initial centres.
TEST(ShadowMethods, FusedMatchesDc) {
  const hs::Strands cloud = hs_test::make_cloud(600, 16, 23, 0.004f, 0.6f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.1f, 0.3f, -1.0f)));
  const hs::Settings st = hs_test::settings(96, kSigma);
  const VisibilityMap dc = build(cloud, light, st, Method::Dc);
  const VisibilityMap fused = build(cloud, light, st, Method::DcFused);
  const VisibilityMap exact = build(cloud, light, st, Method::Exact);
  EXPECT_EQ(dc.stats.geometry_passes, 4);
  EXPECT_EQ(fused.stats.geometry_passes, 3);
  // Same total on every texel: float sums of the same b in the same order, binned differently.
  for (int y = 0; y < st.shadow_resolution; ++y)
    for (int x = 0; x < st.shadow_resolution; ++x) {
      const float Td = dc.texel_optical_depth(x, y, 2.0f);
      ASSERT_NEAR(fused.texel_optical_depth(x, y, 2.0f), Td, 1e-4f * Td + 1e-7f) << x << "," << y;
    }
  // Close V at receivers inside the hair. Fused forms its clusters around the initial centres
  // instead of the means, so its bins differ; its error against exact is of the same size as
  // dc's (within 25%), and the two differ from each other by less than dc's own error.
  const std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  const std::vector<float> vd = hs_test::transmittance(dc, rx), vf = hs_test::transmittance(fused, rx),
                           ve = hs_test::transmittance(exact, rx);
  double mae_dc = 0.0, mae_fused = 0.0, diff = 0.0;
  for (size_t i = 0; i < rx.size(); ++i) {
    mae_dc += std::fabs(vd[i] - ve[i]), mae_fused += std::fabs(vf[i] - ve[i]),
        diff += std::fabs(vd[i] - vf[i]);
  }
  mae_dc /= rx.size(), mae_fused /= rx.size(), diff /= rx.size();
  std::printf("[ fused   ] mean |V - V_exact|: dc %.4f  dc-fused %.4f; mean |V_dc - V_fused| %.4f\n", mae_dc,
              mae_fused, diff);
  EXPECT_LT(mae_fused, 1.25 * mae_dc);
  EXPECT_LT(diff, mae_dc);
}

// Where every texel holds one cluster, dc and dc-fused store the same bits: a flat sheet (many
// fragments at one depth per texel) and sparse tilted strands (one fragment per texel).
TEST(ShadowMethods, FusedIdenticalToDcWithOneClusterPerTexel) {
  const hs::Strands sheet = hs_test::make_sheet(0.0f, 1.0f, 0.01f, 0.003f, 0.3f);
  hs::Strands sparse_;
  for (int i = 0; i < 8; ++i) {  // 8 tilted strands, 0.25 apart: 7.5 texels at res 64, > 2 x 3 sigma
    const float y = -0.875f + 0.25f * float(i);
    hs_test::add_strand(
        sparse_, {{-1.0f, y, 0.3f * float(i % 3)}, {1.0f, y + 0.05f, -0.4f + 0.1f * float(i)}}, 0.004f, 0.7f);
  }
  const hs::Strands& sparse = sparse_;
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const hs::Settings st = hs_test::settings(64, kSigma);
  for (const hs::Strands* hair : {&sheet, &sparse}) {
    const VisibilityMap dc = build(*hair, light, st, Method::Dc);
    const VisibilityMap fused = build(*hair, light, st, Method::DcFused);
    ASSERT_EQ(dc.texels.size(), fused.texels.size());
    size_t covered = 0;
    for (size_t i = 0; i < dc.texels.size(); i += size_t(dc.stride)) covered += dc.texels[i + 2 * 4] > 0.0f;
    EXPECT_GT(covered, 100u);
    EXPECT_TRUE(same_bits(dc.texels, fused.texels));
  }
}

// ---------------------------------------------------------------------------------------------
// Perspective lights. A sheet perpendicular to the light axis is at one view distance z; both
// its projected strand width and spacing scale with 1/z, so its optical depth per texel is the
// same from any distance, and the window fit makes the texel layout the sun's.
TEST(ShadowMethods, FarPointLightMatchesSun) {
  const SheetDesign d{0.2f, 0.5f, 0.1f, 64};
  const hs::Strands sheet = hs_test::make_sheet(0.0f, 1.0f, d.spacing(), d.radius(), d.alpha, 0.37f);
  const hs::Settings st = hs_test::settings(d.res, kSigma);
  const VisibilityMap sun = build(sheet, hs_test::sun({0.0f, 0.0f, -1.0f}), st, Method::Dc);
  // 300 units above a sheet 2.8 across: about 100 times the hair's extent.
  const VisibilityMap far = build(sheet, hs_test::point_light({0.0f, 0.0f, 300.0f}), st, Method::Dc);
  const VisibilityMap near = build(sheet, hs_test::point_light({0.0f, 0.0f, 3.0f}), st, Method::Dc);
  ASSERT_TRUE(far.view.perspective());
  const double scale = sun.view.texels_per_unit(1.0f);
  const double w = 2.0 * d.radius() * scale, p = d.spacing() * scale;
  const double T_model = hs_test::sheet_optical_depth(d.alpha, w, p, kSigma);
  const double tolT = sheet_tolerance(d.alpha, w, p, kSigma, T_model);
  std::vector<glm::vec3> behind;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j)
      behind.emplace_back(-0.45f + 0.15f * float(i), -0.45f + 0.15f * float(j), -0.5f);
  const std::vector<float> vs = hs_test::transmittance(sun, behind),
                           vfar = hs_test::transmittance(far, behind),
                           vnear = hs_test::transmittance(near, behind);
  for (size_t i = 0; i < behind.size(); ++i) {
    const double V_model = std::exp(-T_model);
    // Each within the closed form's bound (see SingleSheetFrontAndBehind)...
    EXPECT_NEAR(vs[i], V_model, V_model * std::expm1(tolT) + 1e-6);
    EXPECT_NEAR(vfar[i], V_model, V_model * std::expm1(tolT) + 1e-6);
    EXPECT_NEAR(vnear[i], V_model, V_model * std::expm1(tolT) + 1e-6);
    // ...and the far light against the sun directly: the same texel layout up to float rounding
    // of the projection, so only fragments at the 3-sigma cut can differ (2 J per texel edge pair).
    EXPECT_NEAR(vfar[i], vs[i], vs[i] * 4.0 * hs_test::sheet_cut_jump(d.alpha, w, kSigma) + 1e-6);
  }
}

// A point light at a moderate distance over two identical sheets at distances 3 and 4.5: the
// farther sheet projects 1.5x thinner strands 1.5x closer together, and casts the same
// attenuation (the 1/z coverage weighting). Without the weighting it would look 1.5x denser.
TEST(ShadowMethods, NearPointLightWeightsCoverageByDistance) {
  const SheetDesign d{0.2f, 0.5f, 0.1f, 64};
  hs::Strands two = hs_test::make_sheet(0.0f, 1.0f, d.spacing(), d.radius(), d.alpha, 0.37f);
  hs_test::append(two, hs_test::make_sheet(-1.5f, 1.0f, d.spacing(), d.radius(), d.alpha, 0.71f));
  const hs::Settings st = hs_test::settings(d.res, kSigma);
  const glm::vec3 light_pos(0.0f, 0.0f, 3.0f);
  const VisibilityMap exact = build(two, hs_test::point_light(light_pos), st, Method::Exact);
  const VisibilityMap dc = build(two, hs_test::point_light(light_pos), st, Method::Dc);
  // Texels per world unit at each sheet: scale / z.
  const double t1 = exact.view.texels_per_unit(1.0f / 3.0f), t2 = exact.view.texels_per_unit(1.0f / 4.5f);
  const double T1 = hs_test::sheet_optical_depth(d.alpha, 2.0 * d.radius() * t1, d.spacing() * t1, kSigma);
  const double T2 = hs_test::sheet_optical_depth(d.alpha, 2.0 * d.radius() * t2, d.spacing() * t2, kSigma);
  const double tol1 = sheet_tolerance(d.alpha, 2.0 * d.radius() * t1, d.spacing() * t1, kSigma, T1);
  const double tol2 = sheet_tolerance(d.alpha, 2.0 * d.radius() * t2, d.spacing() * t2, kSigma, T2);
  // The far sheet's strands are thinner in texels, so -ln(1-a) is a little less non-linear: its T
  // is slightly (under 1%) below the near sheet's, not 1.5x above it.
  std::printf("[ persp.  ] sheet at z = 3: T %.5f; at z = 4.5: T %.5f (ratio %.4f)\n", T1, T2, T2 / T1);
  EXPECT_NEAR(T2 / T1, 1.0, 0.01);
  std::vector<glm::vec3> between, below;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      const float x = -0.3f + 0.15f * float(i), y = -0.3f + 0.15f * float(j);
      between.emplace_back(x, y, -0.75f);
      below.emplace_back(x, y, -3.0f);
    }
  for (const VisibilityMap* map : {&exact, &dc}) {
    SCOPED_TRACE(hs::method_name(map->method));
    const std::vector<float> vb = hs_test::transmittance(*map, between),
                             vl = hs_test::transmittance(*map, below);
    for (size_t i = 0; i < between.size(); ++i) {
      EXPECT_NEAR(vb[i], std::exp(-T1), std::exp(-T1) * std::expm1(tol1) + 1e-6);
      EXPECT_NEAR(vl[i], std::exp(-T1 - T2), std::exp(-T1 - T2) * std::expm1(tol1 + tol2) + 1e-6);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Results never depend on the thread count: tiles accumulate in a fixed order.
TEST(ShadowMethods, ThreadCountIndependence) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 31, 0.005f, 0.5f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.1f, -1.0f)));
  const std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  for (Method m : hs::all_methods()) {
    SCOPED_TRACE(hs::method_name(m));
    std::vector<VisibilityMap> maps;
    std::vector<std::vector<float>> v;
    for (int threads : {1, 2, 4}) {
      hs::Settings st = hs_test::settings(128, kSigma);
      st.threads = threads;
      maps.push_back(build(cloud, light, st, m));
      v.push_back(hs_test::transmittance(maps.back(), rx));
    }
    for (size_t i = 1; i < maps.size(); ++i) {
      SCOPED_TRACE("threads 1 vs " + std::to_string(i == 1 ? 2 : 4));
      const VisibilityMap &a = maps[0], &b = maps[i];
      EXPECT_TRUE(same_bits(a.texels, b.texels));
      EXPECT_TRUE(same_bits(a.exact_offsets, b.exact_offsets));
      EXPECT_TRUE(same_bits(a.exact_depth, b.exact_depth));
      EXPECT_TRUE(same_bits(a.exact_optical_depth, b.exact_optical_depth));
      EXPECT_EQ(a.stats.fragments, b.stats.fragments);
      EXPECT_TRUE(same_bits(v[0], v[i]));
    }
    if (m == Method::Exact) {
      EXPECT_GT(maps[0].exact_depth.size(), 10000u);
    }
  }
}

// Every pass sweeps each tile's fragments, rasterized once into a per-thread buffer; a tile too
// dense for the buffer re-rasterizes for each pass instead. Both must give the same maps to the
// bit, and a buffer reused from build to build must carry nothing over.
TEST(ShadowMethods, KeptFragmentsMatchReRasterizing) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 37, 0.005f, 0.5f);
  const std::vector<hs::Light> lights = {hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.1f, -1.0f))),
                                         hs_test::point_light(glm::vec3(-1.0f, -1.2f, 1.7f))};
  hs::cpu::TileScratch reused;                                  // every build of the loop
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));      // dense tiles cannot be kept
  for (const hs::Light& light : lights) {
    for (Method m : hs::all_methods()) {
      SCOPED_TRACE(hs::method_name(m));
      hs::BuildRequest req;
      req.hair = {&cloud};
      req.light = light;
      req.settings = hs_test::settings(128, kSigma);
      req.method = m;
      const VisibilityMap kept = hs::cpu::build_visibility(req, &reused);
      const VisibilityMap again = hs::cpu::build_visibility(req, &reused);
      const VisibilityMap fallback = hs::cpu::build_visibility(req, &tiny);
      EXPECT_EQ(kept.stats.fallback_tiles, 0u);
      EXPECT_GT(fallback.stats.fallback_tiles, 0u) << "the small buffer should overflow on dense tiles";
      EXPECT_EQ(kept.stats.rasterizations, m == Method::Exact ? 2 : 1);
      for (const VisibilityMap* b : {&again, &fallback}) {
        EXPECT_TRUE(same_bits(kept.texels, b->texels));
        EXPECT_TRUE(same_bits(kept.exact_offsets, b->exact_offsets));
        EXPECT_TRUE(same_bits(kept.exact_depth, b->exact_depth));
        EXPECT_TRUE(same_bits(kept.exact_optical_depth, b->exact_optical_depth));
        EXPECT_EQ(kept.stats.fragments, b->stats.fragments);
      }
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The camera view's MapLookup resolves a map's layout and decode once; every lookup it answers
// must equal VisibilityMap's own bit for bit (exact equality, no tolerance: it runs the same
// kernels on the same operands), for every method, every dc K (each has its own instantiation),
// with and without the opaque depths, at receivers in front of, inside, behind and off the map.
TEST(ShadowMethods, MapLookupMatchesTheMapBitForBit) {
  const hs::Strands cloud = hs_test::make_cloud(300, 12, 17, 0.006f, 0.5f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.3f, -0.2f, -1.0f)));
  std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  uint64_t state = 12345;
  const auto uniform = [&state] {  // [-1.5, 1.5): around and beyond the unit-ball cloud
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return 3.0f * float(state >> 40) / float(1ull << 24) - 1.5f;
  };
  for (int i = 0; i < 3000; ++i) rx.push_back(glm::vec3(uniform(), uniform(), uniform()));
  std::vector<std::pair<Method, int>> cases;
  for (Method m : hs::all_methods()) cases.push_back({m, 0});
  for (int K = 1; K <= 8; ++K) cases.push_back({Method::Dc, K}), cases.push_back({Method::DcFused, K});
  size_t checked = 0, shadowed = 0;
  for (const auto& [method, K] : cases) {
    SCOPED_TRACE(std::string(hs::method_name(method)) + " K " + std::to_string(K));
    hs::Settings st = hs_test::settings(96, kSigma);
    if (K) st.clusters = K;
    VisibilityMap map = build(cloud, light, st, method);
    for (int with_mesh = 0; with_mesh < 2; ++with_mesh) {
      if (with_mesh) {  // a made-up occluder over every third texel, at mid depth
        map.opaque_depth.assign(size_t(map.resolution) * size_t(map.resolution), hs::kNoOccluderDepth);
        for (size_t t = 0; t < map.opaque_depth.size(); t += 3) map.opaque_depth[t] = 0.5f;
      }
      const hs::MapLookup lookup(map);
      for (const glm::vec3& p : rx)
        for (bool with_opaque : {true, false}) {
          const float a = lookup.transmittance(p, with_opaque), b = map.transmittance(p, with_opaque);
          ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << a << " vs " << b;
          ++checked, shadowed += b < 1.0f;
        }
      for (int y = 0; y < map.resolution; y += 5)
        for (int x = 0; x < map.resolution; x += 3)
          for (float s : {0.0f, 0.3f, 0.55f, 1.0f, 2.0f}) {
            const float a = lookup.optical_depth(x, y, s), b = map.texel_optical_depth(x, y, s);
            ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << a << " vs " << b;
          }
    }
  }
  EXPECT_GT(shadowed, checked / 10);  // the receivers do reach the hair's shadow
}
