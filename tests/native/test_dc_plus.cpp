// dc-plus against cases with known answers: one sheet (a step at its depth), K separated sheets
// (one cluster each, T exact between them), fragments drawn from Gaussian mixtures (T against the
// mixture's CDF), q16 against fp32 storage, occupancy bits masking an empty gap, the parameters'
// ranges and the plan's memory. Every tolerance says where its number comes from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <glm/vec3.hpp>

#include "core/error.h"
#include "core/params.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/camera_resolve_simd.h"
#include "cpu/cpu_backend.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_raster_simd.h"
#include "shadow/method.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;
using hs::VisibilityMap;
using hs_test::build;
namespace tx = hs::texel;

constexpr float kSigma = 1.0f;  // kernel_width, texels

// fp16 rounds to nearest with 11 significant bits: a stored weight is within 2^-11 relative, and
// below its normal range (6.1e-5) within half its subnormal step, 2^-25 absolute.
constexpr double kHalfRel = 1.0 / 2048.0;
constexpr double kHalfSubnormal = 1.0 / 33554432.0;
// A float sum of the same ~100 b values against exact's double prefix sum (the dc tests' bound).
constexpr double kSumRel = 1e-5;

hs::Settings dcplus_settings(int res) {
  hs::Settings st = hs_test::settings(res, kSigma);
  EXPECT_EQ(st.dcplus_clusters, 8);  // the recommended defaults, which these tests pin
  EXPECT_EQ(st.dcplus_init, 1);
  EXPECT_EQ(st.dcplus_lloyd_steps, 2);
  EXPECT_EQ(st.dcplus_reconstruction, 1);
  EXPECT_EQ(st.dcplus_storage, 1);
  EXPECT_EQ(st.dcplus_occupancy, 2);
  return st;
}

void texel_of(const VisibilityMap& map, const glm::vec3& p, int& x, int& y) {
  const hs::LightSample ls = map.view.project(p);
  x = int(std::floor(ls.x));
  y = int(std::floor(ls.y));
}

// Sheets of parallel strands perpendicular to a sun along -Z: every fragment of sheet k lies at one
// depth. Strand width w = 0.5 texel; spacing from the wanted T ~ alpha w / p (alpha 0.2).
hs::Strands sheets(int res, const std::vector<float>& z, const std::vector<float>& T_target) {
  const float scale = float(res) / (2.0f * 1.06f);  // texels per unit: LightView's 3% margin
  hs::Strands all;
  for (size_t k = 0; k < z.size(); ++k) {
    const float p_texels = 0.2f * 0.5f / T_target[k];
    hs_test::append(all, hs_test::make_sheet(z[k], 1.0f, p_texels / scale, 0.25f / scale, 0.2f,
                                             0.13f + 0.29f * float(k)));
  }
  return all;
}

// The jump of exact's T across depth d in texel (x, y).
double step_at(const VisibilityMap& exact, int x, int y, float d) {
  return exact.texel_optical_depth(x, y, d + 1e-4f) - exact.texel_optical_depth(x, y, d - 1e-4f);
}

// ---------------------------------------------------------------------------------------------
// One sheet: z_min = z_max, one cluster with sigma 0, so T is a step of the sheet's whole optical
// depth exactly at its depth, for both storages.
TEST(DcPlus, SingleSheetIsOneStep) {
  const hs::Strands sheet = sheets(64, {0.0f}, {1.0f});
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  hs::Settings st = dcplus_settings(64);
  const VisibilityMap exact = build(sheet, light, st, Method::Exact);
  for (int storage : {0, 1}) {
    st.dcplus_storage = storage;
    SCOPED_TRACE(storage ? "q16" : "fp32");
    const VisibilityMap map = build(sheet, light, st, Method::DcPlus);
    EXPECT_EQ(map.stride, storage ? 16 : 28);  // 64 B and 112 B
    EXPECT_EQ(map.stats.bytes_per_texel, storage ? 64.0 : 112.0);
    EXPECT_EQ(map.stats.geometry_passes, 3);
    for (const glm::vec3 where : {glm::vec3(0.0f), glm::vec3(0.3f, -0.4f, 0.0f), glm::vec3(-0.5f, 0.2f, 0.0f)}) {
      int x, y;
      texel_of(map, where, x, y);
      const float d = map.view.project(where).depth;
      const double T = exact.texel_optical_depth(x, y, 2.0f);
      ASSERT_GT(T, 0.5);
      EXPECT_EQ(map.texel_optical_depth(x, y, d - 1e-6f), 0.0f) << "in front of the sheet";
      EXPECT_EQ(map.texel_optical_depth(x, y, d), 0.0f) << "at the sheet (T counts what is strictly in front)";
      const double tol = (storage ? kHalfRel : 0.0) * T + kSumRel * T;
      EXPECT_NEAR(map.texel_optical_depth(x, y, d + 1e-6f), T, tol) << "just behind";
      EXPECT_NEAR(map.texel_optical_depth(x, y, 2.0f), T, tol) << "far behind";
    }
  }
}

// K sheets at distinct depths: each cluster lands on one sheet (its mean at the sheet's depth, its
// spread 0), so between sheets T is the sum of the sheets in front, exactly up to the sums'
// rounding. Quantile centres split the weight in K equal parts, so with equal sheets each centre
// starts on its own sheet; uniform cells do so for equally spaced sheets of any weight.
TEST(DcPlus, SeparatedSheetsOneClusterEach) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  for (int init : {1, 0}) {
    std::vector<float> z, T_target;
    for (int k = 0; k < 8; ++k) z.push_back(-0.2f * float(k)), T_target.push_back(init ? 0.25f : 0.15f + 0.05f * float(k % 3));
    const hs::Strands all = sheets(32, z, T_target);
    hs::Settings st = dcplus_settings(32);
    st.dcplus_init = init;
    const VisibilityMap exact = build(all, light, st, Method::Exact);
    for (int storage : {0, 1}) {
      st.dcplus_storage = storage;
      SCOPED_TRACE(std::string(init ? "quantile" : "uniform") + (storage ? " q16" : " fp32"));
      const VisibilityMap map = build(all, light, st, Method::DcPlus);
      const glm::vec3 where(0.1f, 0.05f, 0.0f);
      int x, y;
      texel_of(map, where, x, y);
      tx::DcPlusTexel c;
      tx::dcplus_decode(map.texels.data() + (size_t(y) * 32 + size_t(x)) * size_t(map.stride), 8, map.format, c);
      const float range = c.z_max - c.z_min;
      double in_front = 0.0;
      for (int k = 0; k < 8; ++k) {
        const float dk = map.view.project({where.x, where.y, z[k]}).depth;
        const double step = step_at(exact, x, y, dk);
        // The mean at the sheet: float moments of identical depths (fp32), or within half a
        // unorm16 step of the texel's range (q16). The spread: 0 up to the same.
        const float mu_tol = storage ? 0.5f * range / 65535.0f + 1e-6f : 1e-6f;
        EXPECT_NEAR(c.mu[k], dk, mu_tol) << "cluster " << k;
        EXPECT_LE(c.sigma[k], mu_tol) << "cluster " << k;
        EXPECT_NEAR(c.W[k], step, (storage ? kHalfRel : 0.0) * step + kSumRel * step) << "cluster " << k;
        // Between sheet k and k + 1 (and behind the last): the sheets in front, exactly.
        in_front += step;
        const float gap = k < 7 ? 0.5f * (dk + map.view.project({where.x, where.y, z[k + 1]}).depth) : 1.5f;
        EXPECT_NEAR(map.texel_optical_depth(x, y, gap), in_front,
                    (storage ? kHalfRel : 0.0) * in_front + 8 * kSumRel * in_front)
            << "behind sheet " << k;
      }
      EXPECT_EQ(map.texel_optical_depth(x, y, c.z_min - 1e-3f), 0.0f) << "in front of the hair";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// dc-plus on one texel's fragments, in arrival order, with the shared kernels only: the CPU
// program's passes (cpu/dc_plus_program.cpp) written out. Returns the texel as stored.
struct Frag {
  float d, b;
};

tx::DcPlusTexel dcplus_texel(const std::vector<Frag>& f, const hs::Settings& st) {
  const int K = st.dcplus_clusters, N = st.dcplus_init == 1 ? st.dcplus_init_slices : 0;
  tx::DcPlusTexel t{};
  t.z_min = 2.0f, t.z_max = -1.0f;
  float b_max = 0.0f, hist[64] = {};
  for (const Frag& g : f) {
    t.z_min = std::min(t.z_min, g.d), t.z_max = std::max(t.z_max, g.d), b_max = std::max(b_max, g.b);
    if (N) hist[tx::uniform_bin(0.0f, 1.0f, N, g.d)] += g.b;
  }
  if (f.empty()) return t;
  float mu[8] = {}, sigma[8] = {}, W[8] = {};
  if (N) tx::quantile_centres(hist, N, t.z_min, t.z_max, K, mu);
  else
    for (int k = 0; k < K; ++k) mu[k] = tx::initial_centre(k, K, t.z_min, t.z_max, 1.0f);
  int n = K;
  for (int step = 1; step <= st.dcplus_lloyd_steps; ++step) {
    float c[8], Ws[8] = {}, M[8] = {}, Q[8] = {};
    std::copy(mu, mu + n, c);
    uint32_t word[2] = {0, 0};
    for (const Frag& g : f) {
      const int k = tx::nearest_centre(c, n, g.d);
      const float r = g.d - c[k];
      Ws[k] += g.b, M[k] += g.b * r, Q[k] += g.b * r * r;
      if (step == st.dcplus_lloyd_steps && g.b > tx::kDcPlusOccupancyRel * b_max) {
        const int cell = st.dcplus_occupancy == 2 ? tx::occupancy_front_cell(t.z_min, t.z_max, g.d)
                                                  : tx::occupancy_cell(t.z_min, t.z_max, g.d);
        word[cell >> 5] |= 1u << (cell & 31);
      }
    }
    n = tx::lloyd_update(Ws, M, Q, c, n, mu, sigma, W);
    if (st.dcplus_occupancy) t.bits_lo = word[0], t.bits_hi = word[1];
  }
  if (st.dcplus_reconstruction == 0) {
    float L[8], R[8], B[8] = {};
    tx::cluster_bins(mu, sigma, n, t.z_min, t.z_max, L, R);
    for (const Frag& g : f) B[tx::histogram_bin(L, R, mu, n, g.d)] += g.b;
    std::copy(B, B + n, W);
  }
  std::copy(mu, mu + 8, t.mu), std::copy(sigma, sigma + 8, t.sigma), std::copy(W, W + 8, t.W);
  return t;
}

// The stored words of `t` as the map holds them, and decoded back (q16: after the round trip).
tx::DcPlusTexel round_trip(const tx::DcPlusTexel& t, int K, uint32_t format, std::vector<float>& words) {
  uint32_t w[3 * 8 + 4] = {};
  tx::dcplus_pack(t, K, format, w);
  words.assign(size_t(HS_DCPLUS_STRIDE(K, format)), 0.0f);
  std::memcpy(words.data(), w, words.size() * sizeof(float));
  tx::DcPlusTexel out;
  tx::dcplus_decode(words.data(), K, format, out);
  return out;
}

// The kernels above are the backend: on every texel of real builds (each choice once) they give
// the stored words bit for bit, which lets the mixture test speak for the library.
TEST(DcPlus, TexelMathReproducesBackend) {
  const hs::Strands cloud = hs_test::make_cloud(300, 12, 11, 0.006f, 0.5f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(-0.2f, 0.5f, -1.0f)));
  hs::Settings base = dcplus_settings(48);
  std::vector<hs::Settings> variants(7, base);
  variants[1].dcplus_init = 0, variants[1].dcplus_storage = 0;
  variants[2].dcplus_reconstruction = 0, variants[2].dcplus_lloyd_steps = 1;
  variants[3].dcplus_clusters = 3, variants[3].dcplus_occupancy = 0, variants[3].dcplus_init_slices = 16;
  variants[4].dcplus_lloyd_steps = 3, variants[4].dcplus_clusters = 5;
  variants[5].dcplus_occupancy = 1;  // equal cells and front cells, whichever is not the default
  variants[6].dcplus_occupancy = 2, variants[6].dcplus_storage = 0, variants[6].dcplus_reconstruction = 0;
  for (const hs::Settings& st : variants) {
    const VisibilityMap map = build(cloud, light, st, Method::DcPlus);
    const hs::cpu::SegmentRaster raster({&cloud}, map.view, st, uint64_t(1) << 30);
    std::vector<std::vector<Frag>> per_texel(size_t(48 * 48));
    for (uint32_t t = 0; t < raster.tile_count(); ++t)
      raster.rasterize_tile(t, [&](const hs::cpu::Fragment& f) { per_texel[f.texel].push_back({f.depth, f.b}); });
    int with_fragments = 0, multi = 0;
    for (size_t i = 0; i < per_texel.size(); ++i) {
      std::vector<float> words;
      const tx::DcPlusTexel t = dcplus_texel(per_texel[i], st);
      round_trip(t, st.dcplus_clusters, map.format, words);
      ASSERT_EQ(0, std::memcmp(words.data(), map.texels.data() + i * size_t(map.stride), words.size() * 4))
          << "texel " << i << " K " << st.dcplus_clusters;
      with_fragments += !per_texel[i].empty();
      multi += t.W[1] > 0.0f;
    }
    EXPECT_GT(with_fragments, 500);
    EXPECT_GT(multi, 100);  // real clustering, not one-cluster texels
  }
}

// Fragments drawn from a known mixture of Q Gaussians along a ray (the paper's Figure 5): the
// reconstructed T against the mixture's own CDF, T_mix(s) = T_total sum_q w_q Phi((s - m_q) / s_q),
// and against the sampled fragments' exact T. 256 fragments of b ~ 3/256 (T_total ~ 3), means in
// [0.05, 0.95], sigma in [0.005, 0.03]; error = mean |V - V_ref| over 400 depths of [z_min, z_max].
struct MixtureErrors {
  double plus_vs_mixture = 0.0, plus_vs_exact = 0.0, dc_vs_exact = 0.0, sample_vs_mixture = 0.0;
};

MixtureErrors mixture_errors(int Q, int rays, uint64_t seed) {
  hs_test::Rng rng(seed);
  const hs::Settings st;  // the defaults: K 8, quantile centres, 2 Lloyd steps, Gaussian, q16, bits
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
    double b_total = 0.0;
    for (Frag& g : f) {
      double u = rng.uniform() * wsum;
      int q = 0;
      while (q + 1 < Q && u >= weight[q]) u -= weight[q], ++q;
      g.d = float(std::min(1.0, std::max(0.0, mean[q] + sd[q] * rng.normal())));
      g.b = float(3.0 / n_frag * rng.uniform(0.5, 1.5));
      b_total += g.b;
    }
    std::vector<float> words;
    const tx::DcPlusTexel t = round_trip(dcplus_texel(f, st), st.dcplus_clusters, hs::method_format(Method::DcPlus, st), words);
    const uint32_t format = hs::method_format(Method::DcPlus, st);
    // The paper's dc (K = 4, 4 passes) on the same fragments, for scale.
    float c[4], W[4] = {}, M[4] = {};
    for (int k = 0; k < 4; ++k) c[k] = tx::initial_centre(k, 4, t.z_min, t.z_max, 1.0f);
    for (const Frag& g : f) {
      const int k = tx::nearest_centre(c, 4, g.d);
      W[k] += g.b, M[k] += g.b * g.d;
    }
    float mu[4], W2[4] = {}, S[4] = {}, sg[4], L[4], R[4], B[4] = {};
    const int n = tx::cluster_means(W, M, 4, mu);
    for (const Frag& g : f) {
      const int k = tx::nearest_centre(mu, n, g.d);
      W2[k] += g.b, S[k] += g.b * (g.d - mu[k]) * (g.d - mu[k]);
    }
    tx::cluster_spreads(W2, S, n, sg);
    tx::cluster_bins(mu, sg, n, t.z_min, t.z_max, L, R);
    for (const Frag& g : f) B[tx::histogram_bin(L, R, mu, n, g.d)] += g.b;

    std::vector<Frag> sorted = f;
    std::sort(sorted.begin(), sorted.end(), [](const Frag& a, const Frag& b) { return a.d < b.d; });
    double err[4] = {};
    size_t front = 0;
    double T_exact = 0.0;
    for (int i = 0; i < n_s; ++i) {
      const float s = t.z_min + (t.z_max - t.z_min) * (float(i) + 0.5f) / float(n_s);
      while (front < sorted.size() && sorted[front].d < s) T_exact += sorted[front++].b;
      double T_mix = 0.0;
      for (int q = 0; q < Q; ++q)
        T_mix += b_total * weight[q] / wsum * 0.5 * std::erfc(-(double(s) - mean[q]) / (sd[q] * std::sqrt(2.0)));
      const double T_plus = tx::dcplus_optical_depth(tx::gaussian_cdf_table().value, t, 8, format, s);
      const double T_dc = tx::optical_depth_bins(L, R, B, n, s);
      err[0] += std::fabs(std::exp(-T_plus) - std::exp(-T_mix));
      err[1] += std::fabs(std::exp(-T_plus) - std::exp(-T_exact));
      err[2] += std::fabs(std::exp(-T_dc) - std::exp(-T_exact));
      err[3] += std::fabs(std::exp(-T_exact) - std::exp(-T_mix));
    }
    e.plus_vs_mixture += err[0] / n_s / rays, e.plus_vs_exact += err[1] / n_s / rays;
    e.dc_vs_exact += err[2] / n_s / rays, e.sample_vs_mixture += err[3] / n_s / rays;
  }
  return e;
}

TEST(DcPlus, GaussianMixturesAlongARay) {
  for (int Q : {2, 4, 8}) {
    const MixtureErrors e = mixture_errors(Q, 200, 101 + uint64_t(Q));
    std::printf("[ mixture ] Q = %d: mean |V - V_mix| dc-plus %.4f (the 256 samples themselves %.4f); "
                "mean |V - V_exact| dc-plus %.4f, dc K4 %.4f\n",
                Q, e.plus_vs_mixture, e.sample_vs_mixture, e.plus_vs_exact, e.dc_vs_exact);
    // With Q <= K every component gets a cluster: the reconstruction is as close to the mixture
    // as the finite sample is (its own sampling error, ~1/sqrt(256) of the CDF, plus 0.01 for
    // what the clusters add), and far closer to the exact T than the paper's 4-means.
    EXPECT_LT(e.plus_vs_mixture, e.sample_vs_mixture + 0.01) << "Q = " << Q;
    EXPECT_LT(e.plus_vs_exact, 0.5 * e.dc_vs_exact) << "Q = " << Q;
  }
}

// The CPU's binary16 conversion (q16 weights; GLSL's packHalf2x16 on the device), by bits: every
// half decodes to its value (checked against ldexp) and re-encodes to itself; every float in a
// sweep of all exponents rounds to the nearer of its two neighbouring halves, ties to even. Where
// the compiler has _Float16 (gcc), both directions also equal its conversion bit for bit.
TEST(DcPlus, HalfConversionIsIeeeRoundToNearestEven) {
  for (uint32_t u = 0; u < 0x10000u; ++u) {
    const uint16_t h = uint16_t(u);
    const uint32_t e = (u >> 10) & 0x1fu, m = u & 0x3ffu;
    const float v = tx::half_value(h);
    if (e == 31u) {
      EXPECT_TRUE(m == 0u ? std::isinf(v) : std::isnan(v)) << u;
      continue;
    }
    const double mag = e == 0u ? std::ldexp(double(m), -24) : std::ldexp(double(m | 0x400u), int(e) - 25);
    ASSERT_EQ(double(v), (u & 0x8000u) ? -mag : mag) << u;
    ASSERT_EQ(tx::half_bits(v), h) << u;  // round trip (-0 included)
#ifdef __FLT16_MAX__
    _Float16 ref;
    std::memcpy(&ref, &h, sizeof ref);
    ASSERT_EQ(v, static_cast<float>(ref)) << u;
#endif
  }
  // Floats between halves: the nearer one, ties to the even code; above 65504 + 16, infinity.
  for (uint32_t f = 0; f < 0x7f800000u; f += 0x1357u) {  // about 1.6 M floats over every exponent
    float x;
    std::memcpy(&x, &f, sizeof x);
    const uint16_t h = tx::half_bits(x);
    const float got = tx::half_value(h);
    if (std::isinf(got)) {
      ASSERT_GE(double(x), 65520.0) << f;
      continue;
    }
    const uint16_t lo = double(got) <= double(x) ? h : uint16_t(h - 1), hi = uint16_t(lo + 1);
    const double dl = double(x) - double(tx::half_value(lo)), dh = double(tx::half_value(hi)) - double(x);
    ASSERT_GE(dl, 0.0) << f;
    ASSERT_GE(dh, 0.0) << f;
    const uint16_t want = dl < dh ? lo : (dh < dl ? hi : ((lo & 1u) ? hi : lo));
    ASSERT_EQ(h, want) << f;
#ifdef __FLT16_MAX__
    const _Float16 ref = static_cast<_Float16>(x);
    uint16_t rb;
    std::memcpy(&rb, &ref, sizeof rb);
    ASSERT_EQ(h, rb) << f;
#endif
  }
}

// ---------------------------------------------------------------------------------------------
// q16 against fp32: behind all the hair T is the sum of the weights in both (the masked CDFs reach
// 1 exactly), so they differ by the fp16 rounding of each weight (2^-11 relative, or 2^-25 absolute
// for a subnormal one: at most K of them); at receivers in
// the hair the means' and spreads' rounding (half a unorm16 step of the texel's range) adds a
// little: measured mean |dV| 1e-5 order, bound 1e-4.
TEST(DcPlus, Q16AgainstFp32) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 3, 0.005f, 0.6f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.2f, -0.3f, -1.0f)));
  hs::Settings st = dcplus_settings(64);
  const VisibilityMap q16 = build(cloud, light, st, Method::DcPlus);
  st.dcplus_storage = 0;
  const VisibilityMap fp32 = build(cloud, light, st, Method::DcPlus);
  int covered = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const double a = q16.texel_optical_depth(x, y, 2.0f), b = fp32.texel_optical_depth(x, y, 2.0f);
      EXPECT_NEAR(a, b, kHalfRel * b + 8 * kHalfSubnormal + 1e-6 * b) << x << "," << y;
      covered += b > 0.0;
    }
  EXPECT_GT(covered, 1000);
  const std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  const std::vector<float> va = hs_test::transmittance(q16, rx), vb = hs_test::transmittance(fp32, rx);
  double mean = 0.0, worst = 0.0;
  for (size_t i = 0; i < rx.size(); ++i) {
    mean += std::fabs(double(va[i]) - double(vb[i])) / double(rx.size());
    worst = std::max(worst, std::fabs(double(va[i]) - double(vb[i])));
  }
  std::printf("[ q16     ] mean |V_q16 - V_fp32| %.2e, max %.2e over %zu receivers\n", mean, worst, rx.size());
  EXPECT_LT(mean, 1e-4);
}

// Two equal sheets far apart and one cluster: its Gaussian spans the gap. The occupancy bits (set
// only in the sheets' cells) restrict it to those cells: T is 0 in front, flat across the whole gap
// (with equal cells at half the total: the mean lies midway, the two cells hold equal mass), and
// the total behind. Without the bits T rises through the gap.
TEST(DcPlus, OccupancyBitsMaskAnEmptyGap) {
  for (int occupancy : {1, 2}) {  // equal cells, front cells: both hold each sheet in one cell
  SCOPED_TRACE(occupancy);
  const hs::Strands two = sheets(32, {0.0f, -0.8f}, {0.5f, 0.5f});
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  hs::Settings st = dcplus_settings(32);
  st.dcplus_occupancy = occupancy;
  st.dcplus_clusters = 1;
  st.dcplus_init = 0;
  const VisibilityMap exact = build(two, light, st, Method::Exact);
  const VisibilityMap masked = build(two, light, st, Method::DcPlus);
  st.dcplus_occupancy = 0;
  const VisibilityMap plain = build(two, light, st, Method::DcPlus);
  int x, y;
  texel_of(masked, glm::vec3(0.1f, 0.05f, 0.0f), x, y);
  const float d0 = masked.view.project({0.1f, 0.05f, 0.0f}).depth, d1 = masked.view.project({0.1f, 0.05f, -0.8f}).depth;
  const double T0 = step_at(exact, x, y, d0), T1 = step_at(exact, x, y, d1);
  // Tolerance of the flat value: fp16 weight, the CDF table's interpolation (3e-6 per lookup, four
  // per cell pair), and the mean's offset from midway by the sheets' unequal sums (|T0 - T1| / 2).
  const double tol = kHalfRel * (T0 + T1) + 1e-5 + 0.5 * std::fabs(T0 - T1);
  EXPECT_EQ(masked.texel_optical_depth(x, y, d0 - 1e-4f), 0.0f);
  float first = -1.0f;
  for (int i = 1; i < 10; ++i) {
    const float s = d0 + (d1 - d0) * (0.05f + 0.09f * float(i));
    const float T = masked.texel_optical_depth(x, y, s);
    if (first < 0.0f) first = T;
    EXPECT_EQ(T, first) << "the gap is flat";
    if (occupancy == 1) {
      EXPECT_NEAR(T, 0.5 * (T0 + T1), tol);
    }
  }
  // The flat value from the stored cluster: W times the Gaussian's mass in the front sheet's cell
  // over its mass in both cells (double-precision erfc). Equal cells hold equal mass about a mean
  // midway (the check above); front cells make the first cell 1/3 and the last 5/3 of the equal
  // width, so the front sheet gets about a sixth: the mask's known bias for a cluster spanning a
  // gap, which K = 8 clusters rarely leave. Tolerance: the CDF table's interpolation, 3e-6 in each
  // of four lookups, relative to the two cells' mass.
  {
    tx::DcPlusTexel c;
    tx::dcplus_decode(masked.texels.data() + (size_t(y) * 32 + size_t(x)) * size_t(masked.stride), 1, masked.format, c);
    const auto Phi = [&](double z) { return 0.5 * std::erfc(-(z - c.mu[0]) / (c.sigma[0] * std::sqrt(2.0))); };
    const auto edge = [&](int j) { return double(tx::occupancy_edge(masked.format, c.z_min, c.z_max, j)); };
    const double m0 = Phi(edge(1)) - Phi(edge(0)), m1 = Phi(edge(64)) - Phi(edge(63));
    ASSERT_EQ(c.bits_lo, 1u);
    ASSERT_EQ(c.bits_hi, 1u << 31);
    EXPECT_NEAR(first, c.W[0] * m0 / (m0 + m1), c.W[0] * 4.0 * 3e-6 / (m0 + m1));
  }
  EXPECT_NEAR(masked.texel_optical_depth(x, y, 2.0f), T0 + T1, kHalfRel * (T0 + T1) + kSumRel * (T0 + T1));
  const float early = plain.texel_optical_depth(x, y, d0 + 0.2f * (d1 - d0)),
              late = plain.texel_optical_depth(x, y, d0 + 0.8f * (d1 - d0));
  EXPECT_GT(late - early, 0.2 * (T0 + T1)) << "without bits the Gaussian fills the gap";
  }
}

// The lookup walks only the occupied runs near s's own clusters (dcplus_optical_depth's skips). A
// straightforward walk of every run for every cluster must give the same T to the bit: the skipped
// runs and clusters add exactly 0 (or, for a cluster wholly in front of s, the same to front as to
// total). Random texels over both cell kinds, spreads down to 0 and depths on and near the
// skips' edges (mu +- 1.01 kCdfRange sigma).
float walk_every_run(const tx::DcPlusTexel& t, int K, uint32_t format, float s) {
  const float* cdf = tx::gaussian_cdf_table().value;
  if (!(t.z_max >= t.z_min)) return 0.0f;
  float T = 0.0f;
  for (int k = 0; k < K; ++k) {
    if (!(t.W[k] > 0.0f) && k >= 1) {
      bool later = false;
      for (int j = k + 1; j < K; ++j) later = later || t.W[j] > 0.0f;
      if (!later) break;  // the clusters up to the last one with weight, as the lookup takes
    }
    const float Fs = tx::dcplus_cdf(cdf, false, t.mu[k], t.sigma[k], 0.0f, 0.0f, s);
    float total = 0.0f, front = 0.0f;
    for (int word = 0; word < 2; ++word) {
      uint32_t bits = word == 0 ? t.bits_lo : t.bits_hi;
      while (bits != 0u) {  // the runs as the lookup cuts them
        const int first = __builtin_ctz(bits);
        const uint32_t rest = ~(bits >> uint32_t(first));
        const int len = rest == 0u ? 32 - first : __builtin_ctz(rest);
        bits = len + first >= 32 ? 0u : bits & ~(((1u << uint32_t(len)) - 1u) << uint32_t(first));
        const float a = tx::occupancy_edge(format, t.z_min, t.z_max, 32 * word + first);
        const float b = tx::occupancy_edge(format, t.z_min, t.z_max, 32 * word + first + len);
        const float Fa = tx::dcplus_cdf(cdf, false, t.mu[k], t.sigma[k], 0.0f, 0.0f, a);
        const float Fb = tx::dcplus_cdf(cdf, false, t.mu[k], t.sigma[k], 0.0f, 0.0f, b);
        total += Fb - Fa;
        if (s > a) front += (s >= b ? Fb : Fs) - Fa;
      }
    }
    const float f = total > tx::kDcPlusMinMaskedMass ? front / total : Fs;
    T += t.W[k] * f;
  }
  return T;
}

TEST(DcPlus, LookupSkipsOnlyWhatAddsNothing) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  int compared = 0, skipped_clusters = 0;
  for (const uint32_t format : {uint32_t(HS_DCPLUS_OCCUPANCY), uint32_t(HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS),
                                uint32_t(HS_DCPLUS_OCCUPANCY | HS_DCPLUS_Q16 | HS_DCPLUS_FRONT_CELLS)}) {
    for (int trial = 0; trial < 400; ++trial) {
      const int K = 1 + int(rng() % 8);
      tx::DcPlusTexel t{};
      t.z_min = 0.2f + 0.3f * unit(rng);
      t.z_max = t.z_min + (trial % 17 == 0 ? 0.0f : 0.4f * unit(rng));
      for (int k = 0; k < K; ++k) {
        t.mu[k] = t.z_min + (t.z_max - t.z_min) * unit(rng);
        t.sigma[k] = trial % 5 == 0 && k == 0 ? 0.0f : (t.z_max - t.z_min + 1e-3f) * 0.1f * unit(rng);
        t.W[k] = trial % 7 == 3 && k == K / 2 ? 0.0f : 2.0f * unit(rng);
      }
      const uint64_t bits = (uint64_t(rng()) << 32 | rng()) & (uint64_t(rng()) << 32 | rng());
      t.bits_lo = uint32_t(bits), t.bits_hi = uint32_t(bits >> 32);
      std::vector<float> depths = {t.z_min - 0.01f, t.z_min, t.z_max, t.z_max + 0.01f};
      for (int i = 0; i < 6; ++i) depths.push_back(t.z_min + (t.z_max - t.z_min) * unit(rng));
      for (int k = 0; k < K; ++k) {
        const float reach = 1.01f * tx::kCdfRange * t.sigma[k];
        for (const float edge : {t.mu[k] - reach, t.mu[k] + reach, t.mu[k]})
          for (const float d : {std::nextafter(edge, -1.0f), edge, std::nextafter(edge, 2.0f)}) depths.push_back(d);
      }
      for (const float s : depths) {
        const float fast = tx::dcplus_optical_depth(tx::gaussian_cdf_table().value, t, K, format, s);
        const float slow = walk_every_run(t, K, format, s);
        ASSERT_EQ(std::memcmp(&fast, &slow, sizeof fast), 0)
            << "format " << format << " trial " << trial << " s " << s << ": " << fast << " against " << slow;
        ++compared;
        for (int k = 0; k < K; ++k) {
          const float reach = t.sigma[k] > 0.0f ? 1.01f * tx::kCdfRange * t.sigma[k] : 0.0f;
          skipped_clusters += s > t.mu[k] + reach || s < t.mu[k] - reach;
        }
      }
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_GT(skipped_clusters, compared) << "the skips were exercised";
}

// A dc-plus map for the lookup tests, `texels` texels a side: row 0 random texels of K clusters in
// `format` (spreads down to 0 and 1e-7, zero, tiny and infinite weights, a texel without fragments
// at x = 1 and ones with z_max = z_min, occupancy bits random or all set), each given to `edit`
// before it is packed; the other rows without fragments, as a build leaves them.
template <class Edit>
hs::VisibilityMap lookup_test_map(std::mt19937& rng, int K, uint32_t format, int texels, Edit edit) {
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  hs::VisibilityMap map;
  map.method = hs::Method::DcPlus;
  map.resolution = texels;
  map.layers = K;
  map.format = format;
  map.stride = HS_DCPLUS_STRIDE(K, format);
  map.texels.assign(size_t(texels) * size_t(texels) * size_t(map.stride), 0.0f);
  for (int x = 0; x < texels; ++x) {
    tx::DcPlusTexel t{};
    t.z_min = 0.1f + 0.5f * unit(rng);
    t.z_max = t.z_min + (x % 11 == 0 ? 0.0f : 0.4f * unit(rng));
    if (x == 1) t.z_min = float(HS_NO_FRAGMENT_DEPTH), t.z_max = 0.0f;
    for (int k = 0; k < K; ++k) {
      t.mu[k] = t.z_min + (t.z_max - t.z_min) * unit(rng);
      const float spread = (t.z_max - t.z_min + 1e-3f) * (x % 3 == 0 ? 0.01f : 0.15f);
      t.sigma[k] = x % 5 == 0 && k == 0 ? 0.0f : (x % 13 == 0 ? 1e-7f : spread * unit(rng));
      t.W[k] = x % 7 == 3 && k == K / 2 ? 0.0f : (x % 17 == 4 ? 1e-6f : 2.0f * unit(rng));
      if (x == 6 && k == K - 1) t.W[k] = std::numeric_limits<float>::infinity();
    }
    const uint64_t bits = (uint64_t(rng()) << 32 | rng()) & (x % 2 ? ~uint64_t(0) : uint64_t(rng()) << 32 | rng());
    t.bits_lo = uint32_t(bits), t.bits_hi = uint32_t(bits >> 32);
    edit(x, t);
    uint32_t words[3 * tx::kMaxK + 4] = {};
    tx::dcplus_pack(t, K, format, words);
    std::memcpy(map.texels.data() + size_t(x) * size_t(map.stride), words, sizeof(float) * size_t(map.stride));
  }
  for (int x = 0; x < texels; ++x)
    for (int y = 1; y < texels; ++y)
      map.texels[(size_t(y) * size_t(texels) + size_t(x)) * size_t(map.stride) + HS_DCPLUS_Z_MIN_AT] =
          float(HS_NO_FRAGMENT_DEPTH);
  return map;
}

// The camera view's dc-plus lookup (MapLookup: K and the format as constants, decoded from the
// words, the flat parts of the CDFs and the runs behind every walking cluster left out) against
// texel::dcplus_decode + texel::dcplus_optical_depth, to the bit: random texels in every format
// (ramp ones take the generic lookup), spreads down to 0, zero, tiny and infinite weights, a
// texel without fragments and one with z_min = z_max, and depths on and beside every cluster's
// reach mu -+ 1.01 kCdfRange sigma, its mean, z_min, z_max and every run's edges.
TEST(DcPlus, MapLookupMatchesTheKernelBitForBit) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const float* cdf = tx::gaussian_cdf_table().value;
  int compared = 0, outside = 0, beyond_runs = 0;
  for (uint32_t format = 0; format < 16; ++format) {
    if ((format & HS_DCPLUS_FRONT_CELLS) != 0u && (format & HS_DCPLUS_OCCUPANCY) == 0u) continue;
    for (int K = 1; K <= tx::kMaxK; ++K) {
      constexpr int kTexels = 48;
      const hs::VisibilityMap map = lookup_test_map(rng, K, format, kTexels, [](int, tx::DcPlusTexel&) {});
      const hs::MapLookup lookup(map);
      for (int x = 0; x < kTexels; ++x) {
        tx::DcPlusTexel d;
        tx::dcplus_decode(map.texels.data() + size_t(x) * size_t(map.stride), K, format, d);
        std::vector<float> depths = {0.0f, d.z_min, d.z_max, std::nextafter(d.z_min, -1.0f), std::nextafter(d.z_max, 3.0f)};
        for (int i = 0; i < 4; ++i) depths.push_back(d.z_min + (d.z_max - d.z_min) * unit(rng));
        for (int j = 0; j <= tx::kDcPlusCells; ++j) depths.push_back(tx::occupancy_edge(format, d.z_min, d.z_max, j));
        for (int k = 0; k < K; ++k) {
          const float reach = d.sigma[k] > 0.0f ? 1.01f * tx::kCdfRange * d.sigma[k] : 0.0f;
          for (const float edge : {d.mu[k] - reach, d.mu[k] + reach, d.mu[k]})
            for (const float e : {std::nextafter(edge, -1.0f), edge, std::nextafter(edge, 3.0f)}) depths.push_back(e);
        }
        for (const float s : depths) {
          const float fast = lookup.optical_depth(x, 0, s);
          const float kernel = tx::dcplus_optical_depth(cdf, d, K, format, s);
          ASSERT_EQ(std::memcmp(&fast, &kernel, sizeof fast), 0)
              << "format " << format << " K " << K << " texel " << x << " s " << s << ": " << fast << " against "
              << kernel;
          ++compared;
          float hi_max = -1.0f;
          for (int k = 0; k < K; ++k) {
            const float reach = d.sigma[k] > 0.0f ? 1.01f * tx::kCdfRange * d.sigma[k] : 0.0f;
            const bool out = s > d.mu[k] + reach || s < d.mu[k] - reach;
            outside += out && d.W[k] > 0.0f;
            if (!out) hi_max = std::max(hi_max, d.mu[k] + reach);
          }
          beyond_runs += (format & HS_DCPLUS_OCCUPANCY) != 0u && hi_max >= 0.0f && d.z_max > hi_max;
        }
        for (int y = 1; y < 3; ++y) EXPECT_EQ(lookup.optical_depth(x, y, 0.5f), 0.0f);  // no fragment
      }
    }
  }
  EXPECT_GT(compared, 100000);
  EXPECT_GT(outside, compared) << "the flat parts were exercised";
  EXPECT_GT(beyond_runs, compared / 10) << "runs behind every walking cluster were exercised";
}

TEST(DcPlus, VectorLookupMatchesMapLookupBitForBit) {
  // The vector resolve's dc-plus lookup (dcplus_depth_simd: a (texel, s) pair a lane, the run walk a
  // masked loop over the lanes' runs in step) runs MapLookup's kernel lane by lane, so T(s) must be
  // MapLookup::optical_depth's and texel::dcplus_optical_depth's float, on every target: no
  // tolerance. Random texels in every format without ramps (fp32 and q16, no bits, equal and front
  // cells) at K 4 and 8, spreads 0 and 1e-7, zero, tiny and infinite weights, texels with one depth
  // (z_max = z_min) and none; depths on and beside every reach edge, the CDF table's ends, mu, z_min,
  // z_max and every cell edge, in front of z_min and behind z_max. The pairs are shuffled, so a vector's lanes hold
  // different texels, whose walks end after different runs. Other K and the ramps have no vector form.
  std::mt19937 rng(29);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const float* cdf = tx::gaussian_cdf_table().value;
  size_t compared = 0, walked = 0;
  for (uint32_t format = 0; format < 16; ++format) {
    if ((format & HS_DCPLUS_FRONT_CELLS) != 0u && (format & HS_DCPLUS_OCCUPANCY) == 0u) continue;
    for (int K = 1; K <= tx::kMaxK; ++K) {
      constexpr int kTexels = 40;
      const VisibilityMap map = lookup_test_map(rng, K, format, kTexels, [K](int x, tx::DcPlusTexel& t) {
        if (x == 9)  // weight only in the first cluster
          for (int k = 0; k < K; ++k) t.W[k] = k == 0 ? 1.0f : 0.0f;
        if (x == 4) t.bits_lo = 0u;             // runs only in the second word
        if (x == 8) t.bits_hi = 0x80000001u;    // runs at both ends of a word
        if (x == 10) t.bits_lo = t.bits_hi = 0u;  // no cell occupied
      });
      const hs::MapLookup lookup(map);
      std::vector<uint32_t> texel;
      std::vector<float> depth;
      for (int x = 0; x < kTexels; ++x) {
        tx::DcPlusTexel d;
        tx::dcplus_decode(map.texels.data() + size_t(x) * size_t(map.stride), K, format, d);
        std::vector<float> depths = {0.0f, -0.1f, 1.5f, d.z_min, d.z_max, std::nextafter(d.z_min, -1.0f),
                                     std::nextafter(d.z_max, 3.0f), std::nextafter(d.z_min, 3.0f)};
        for (int i = 0; i < 6; ++i) depths.push_back(d.z_min + (d.z_max - d.z_min) * unit(rng));
        for (int j = 0; j <= tx::kDcPlusCells; ++j) {
          const float e = tx::occupancy_edge(format, d.z_min, d.z_max, j);
          depths.push_back(e);
          if (j % 8 == 0) depths.push_back(std::nextafter(e, 3.0f)), depths.push_back(std::nextafter(e, -1.0f));
        }
        for (int k = 0; k < K; ++k) {
          // The skips' edges (the reach with its margin) and the table's own (kCdfRange sigma), with a
          // few ulps either side of the latter, where (s - mu) / sigma rounds across the table's end.
          const float reach = d.sigma[k] > 0.0f ? 1.01f * tx::kCdfRange * d.sigma[k] : 0.0f;
          const float table_end = tx::kCdfRange * d.sigma[k];
          for (const float edge : {d.mu[k] - reach, d.mu[k] + reach, d.mu[k]})
            for (const float e : {std::nextafter(edge, -1.0f), edge, std::nextafter(edge, 3.0f)}) depths.push_back(e);
          for (const float edge : {d.mu[k] - table_end, d.mu[k] + table_end}) {
            float below = edge, above = edge;
            for (int ulp = 0; ulp < 4; ++ulp) {
              depths.push_back(below), depths.push_back(above);
              below = std::nextafter(below, -1.0f), above = std::nextafter(above, 3.0f);
            }
          }
        }
        for (const float s : depths) texel.push_back(uint32_t(x)), depth.push_back(s);
        texel.push_back(uint32_t(kTexels + x)), depth.push_back(depths[size_t(x) % depths.size()]);  // no fragment
      }
      for (size_t i = texel.size() - 1; i > 0; --i) {  // shuffled: lanes of different texels
        const size_t j = size_t(rng()) % (i + 1);
        std::swap(texel[i], texel[j]);
        std::swap(depth[i], depth[j]);
      }
      const bool vector = (K == 4 || K == 8) && (format & HS_DCPLUS_RAMP) == 0u;
      for (int64_t target : hs::cpu::simd_raster_targets()) {
        hs::cpu::force_simd_raster_target(target);
        SCOPED_TRACE("format " + std::to_string(format) + ", K " + std::to_string(K) + ", target " +
                     hs::cpu::resolve_simd_target_name());
        std::vector<float> T(texel.size(), -1.0f);
        ASSERT_EQ(hs::cpu::dcplus_depth_simd(lookup, texel.data(), depth.data(), texel.size(), T.data()), vector);
        if (!vector) {
          EXPECT_EQ(T[0], -1.0f) << "nothing written";
          continue;
        }
        for (size_t i = 0; i < texel.size(); ++i) {
          const int x = int(texel[i] % kTexels), y = int(texel[i] / kTexels);
          const float ref = lookup.optical_depth(x, y, depth[i]);
          tx::DcPlusTexel d;
          tx::dcplus_decode(map.texels.data() + size_t(texel[i]) * size_t(map.stride), K, format, d);
          const float kernel = tx::dcplus_optical_depth(cdf, d, K, format, depth[i]);
          ASSERT_EQ(std::memcmp(&T[i], &ref, sizeof(float)), 0)
              << "texel " << x << ", " << y << " s " << depth[i] << ": " << T[i] << " against " << ref;
          ASSERT_EQ(std::memcmp(&ref, &kernel, sizeof(float)), 0);
          ++compared;
          walked += (format & HS_DCPLUS_OCCUPANCY) != 0u && y == 0 && T[i] > 0.0f && depth[i] > d.z_min &&
                    depth[i] < d.z_max;
        }
      }
      hs::cpu::force_simd_raster_target(0);
    }
  }
  EXPECT_GT(compared, 50000u);
  EXPECT_GT(walked, compared / 4) << "depths inside occupied texels' ranges were exercised";
}

// Front cells: the edges rise from z_min to z_max, cell j's width is e'(x) range / 64 at its middle
// x (e(x) = ((1 + p x)^2 - 1) / a, e'(x) = 2 p (1 + p x) / a: growing linearly toward z_max), and
// every depth falls in the cell whose edges hold it (a depth exactly on an edge may round to either
// neighbour: the build's sqrt against the lookup's square, so there the test allows one cell).
TEST(DcPlus, FrontCellsPartitionTheRange) {
  const uint32_t front = HS_DCPLUS_OCCUPANCY | HS_DCPLUS_FRONT_CELLS;
  EXPECT_EQ(tx::kDcPlusFrontP, std::sqrt(1.0f + tx::kDcPlusFrontA) - 1.0f);  // e(1) = 1
  for (const float lo : {0.0f, 0.137f, 0.6f}) {
    const float hi = lo + 0.31f, range = hi - lo;
    EXPECT_EQ(tx::occupancy_edge(front, lo, hi, 0), lo);
    EXPECT_EQ(tx::occupancy_edge(front, lo, hi, tx::kDcPlusCells), hi);
    // The equal cells' edges as before: z_min + j (range / 64).
    EXPECT_EQ(tx::occupancy_edge(HS_DCPLUS_OCCUPANCY, lo, hi, 5), lo + 5.0f * (range / 64.0f));
    for (int j = 0; j < tx::kDcPlusCells; ++j) {
      const float a = tx::occupancy_edge(front, lo, hi, j), b = tx::occupancy_edge(front, lo, hi, j + 1);
      ASSERT_LT(a, b) << j;
      const double p = tx::kDcPlusFrontP, x = (double(j) + 0.5) / 64.0;
      const double expected = 2.0 * p * (1.0 + p * x) / tx::kDcPlusFrontA * range / 64.0;
      // Width against e' at the cell's middle: e is quadratic, so the midpoint rule is exact; float
      // rounding of the two edges (ulp of ~1 over range / 192 ~ 1.6e-3) adds 1e-4 relative.
      EXPECT_NEAR(b - a, expected, 1e-4 * range + 1e-4 * expected) << j;
      for (const float f : {0.25f, 0.5f, 0.75f}) EXPECT_EQ(tx::occupancy_front_cell(lo, hi, a + f * (b - a)), j) << j;
      EXPECT_LE(std::abs(tx::occupancy_front_cell(lo, hi, a) - j), 1) << j;
    }
    EXPECT_EQ(tx::occupancy_front_cell(lo, hi, lo - 0.1f), 0);
    EXPECT_EQ(tx::occupancy_front_cell(lo, hi, hi), tx::kDcPlusCells - 1);
    EXPECT_EQ(tx::occupancy_front_cell(lo, hi, hi + 0.1f), tx::kDcPlusCells - 1);
  }
  EXPECT_EQ(tx::occupancy_front_cell(0.3f, 0.3f, 0.3f), 0);  // one depth: one cell
}

// ---------------------------------------------------------------------------------------------
TEST(DcPlus, EveryParameterRangeIsChecked) {
  const auto error_of = [](const char* name, double value) -> std::string {
    hs::Settings s;
    try {
      hs::set_param(s, name, value, true);
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::InvalidArgument);
      EXPECT_EQ(s.dcplus_clusters, hs::Settings{}.dcplus_clusters);  // unchanged on error
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of("dcplus_clusters", 0), "dcplus_clusters must be in [1, 8] (got 0)");
  EXPECT_EQ(error_of("dcplus_clusters", 9), "dcplus_clusters must be in [1, 8] (got 9)");
  EXPECT_EQ(error_of("dcplus_init", 2), "dcplus_init must be in [0, 1] (got 2)");
  EXPECT_EQ(error_of("dcplus_init_slices", 3), "dcplus_init_slices must be in [4, 64] (got 3)");
  EXPECT_EQ(error_of("dcplus_init_slices", 65), "dcplus_init_slices must be in [4, 64] (got 65)");
  EXPECT_EQ(error_of("dcplus_lloyd_steps", 0), "dcplus_lloyd_steps must be in [1, 3] (got 0)");
  EXPECT_EQ(error_of("dcplus_lloyd_steps", 4), "dcplus_lloyd_steps must be in [1, 3] (got 4)");
  EXPECT_EQ(error_of("dcplus_reconstruction", -1), "dcplus_reconstruction must be in [0, 1] (got -1)");
  EXPECT_EQ(error_of("dcplus_storage", 2), "dcplus_storage must be in [0, 1] (got 2)");
  EXPECT_EQ(error_of("dcplus_occupancy", 3), "dcplus_occupancy must be in [0, 2] (got 3)");
  for (const char* ok : {"dcplus_clusters", "dcplus_lloyd_steps"}) EXPECT_EQ(error_of(ok, 1), "");
  EXPECT_EQ(error_of("dcplus_occupancy", 0), "");
  // Named choices (the CLI's --set takes them).
  double v = -1.0;
  EXPECT_TRUE(hs::choice_value(hs::settings_param("dcplus_init"), "quantile", v));
  EXPECT_EQ(v, 1.0);
  EXPECT_TRUE(hs::choice_value(hs::settings_param("dcplus_reconstruction"), "ramp", v));
  EXPECT_EQ(v, 0.0);
  EXPECT_TRUE(hs::choice_value(hs::settings_param("dcplus_occupancy"), "bits64", v));
  EXPECT_EQ(v, 1.0);
  EXPECT_TRUE(hs::choice_value(hs::settings_param("dcplus_occupancy"), "bits64_front", v));
  EXPECT_EQ(v, 2.0);
  EXPECT_TRUE(hs::choice_value(hs::settings_param("dcplus_storage"), "q16", v));
  EXPECT_EQ(v, 1.0);
  EXPECT_FALSE(hs::choice_value(hs::settings_param("dcplus_storage"), "q1", v));
  EXPECT_FALSE(hs::choice_value(hs::settings_param("dcplus_clusters"), "eight", v));
}

// The plan: bytes and passes of the choices, and the quantile histogram in the working bytes, so
// memory_limit_mb refuses what does not fit.
TEST(DcPlus, PlanBytesPassesAndBudget) {
  hs::Settings st;
  hs::MethodPlan p = hs::method_plan(Method::DcPlus, st);
  EXPECT_EQ(p.bytes_per_texel, 64.0);  // 8 + 8 x (2 + 2 + 2) + 8
  int geometry = 0;
  for (const hs::PassPlan& pass : p.passes) geometry += pass.kind == hs::PassKind::Geometry;
  EXPECT_EQ(geometry, 3);
  EXPECT_EQ(p.working_bytes_per_texel, 4u * (3 + 64 + 24) + 12 + 64);
  st.dcplus_reconstruction = 0, st.dcplus_lloyd_steps = 3, st.dcplus_storage = 0, st.dcplus_occupancy = 0;
  st.dcplus_clusters = 3;
  p = hs::method_plan(Method::DcPlus, st);
  EXPECT_EQ(p.bytes_per_texel, 4.0 * (2 + 9));
  geometry = 0;
  for (const hs::PassPlan& pass : p.passes) geometry += pass.kind == hs::PassKind::Geometry;
  EXPECT_EQ(geometry, 5);  // range, 3 Lloyd steps, histogram
  st = hs::Settings{};
  st.dcplus_clusters = 5;
  EXPECT_EQ(hs::method_plan(Method::DcPlus, st).bytes_per_texel, 8.0 + 5 * 6 + 2 + 8);  // fp16 pairs: 3 words

  // 2048^2 texels x 440 B is 1.8 GB: refused under a 1 GB limit, by name.
  const hs::Strands cloud = hs_test::make_cloud(20, 4, 5, 0.01f, 0.5f);
  st = hs_test::settings(2048, kSigma);
  st.memory_limit_mb = 1024;
  try {
    build(cloud, hs_test::sun({0, 0, -1}), st, Method::DcPlus);
    ADD_FAILURE() << "not refused";
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::OutOfMemory);
    EXPECT_NE(std::string(e.what()).find("dc-plus"), std::string::npos) << e.what();
  }
}

TEST(DcPlus, ThreadCountIndependence) {
  const hs::Strands cloud = hs_test::make_cloud(400, 16, 21, 0.005f, 0.6f);
  const hs::Light light = hs_test::point_light({0.3f, -0.2f, 4.0f});
  hs::Settings st = dcplus_settings(80);
  st.threads = 1;
  const VisibilityMap one = build(cloud, light, st, Method::DcPlus);
  st.threads = 2;
  const VisibilityMap two = build(cloud, light, st, Method::DcPlus);
  ASSERT_EQ(one.texels.size(), two.texels.size());
  EXPECT_EQ(0, std::memcmp(one.texels.data(), two.texels.data(), one.texels.size() * sizeof(float)));
}

}  // namespace
