// The light-view segment rasterizer (cpu/segment_raster.h) on its own: coverage sums, partition
// of unity along a strand, degenerate strands, the ribbon footprint and fragment depths.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/error.h"
#include "core/light_view.h"
#include "core/settings.h"
#include "core/strands.h"
#include "cpu/segment_raster.h"
#include "test_scenes.h"

namespace {

using hs::cpu::Fragment;
using hs::cpu::SegmentRaster;

constexpr uint64_t kMemory = uint64_t(1) << 30;

// The light view used by these tests: a sun travelling along -Z (view x = world x, y = world y),
// fitted to the hair plus a frame [-1, 1]^3, so strands inside it keep their whole footprint on
// the map. At 64 texels the scale is 64 / (2 * 1.06) = 30.2 texels per unit.
hs::LightView fit_view(const std::vector<const hs::Strands*>& hair, const hs::Light& light, int res) {
  std::vector<glm::vec3> pts;
  for (float x : {-1.0f, 1.0f})
    for (float y : {-1.0f, 1.0f})
      for (float z : {-1.0f, 1.0f}) pts.emplace_back(x, y, z);
  for (const hs::Strands* s : hair) pts.insert(pts.end(), s->points.begin(), s->points.end());
  return hs::LightView::fit(light, pts, res);
}

std::vector<Fragment> rasterize(const std::vector<const hs::Strands*>& hair, const hs::LightView& view,
                                float sigma) {
  const SegmentRaster raster(hair, view, hs_test::settings(view.resolution(), sigma), kMemory);
  std::vector<Fragment> out;
  for (uint32_t t = 0; t < raster.tile_count(); ++t)
    raster.rasterize_tile(t, [&](const Fragment& f) { out.push_back(f); });
  return out;
}

double opacity_of(const Fragment& f) { return double(f.a); }  // the fragment's opacity a (b = -ln(1 - a))

std::map<uint32_t, double> opacity_per_texel(const std::vector<Fragment>& frags) {
  std::map<uint32_t, double> a;
  for (const Fragment& f : frags) a[f.texel] += opacity_of(f);
  return a;
}

hs::Strands one_strand(const std::vector<glm::vec3>& pts, float radius, float opacity) {
  hs::Strands s;
  hs_test::add_strand(s, pts, radius, opacity);
  return s;
}

// Normal pdf and tail, for the bounds below.
double phi(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2.0 * M_PI); }
double Phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

// Fraction of a prefiltered box of width w (texels) that lies beyond the 3-sigma support
// |x| > w/2 + 3 sigma, which the rasterizer drops (~0.27% for a thin strand).
double dropped_tail(double w, double sigma) {
  const double cut = 0.5 * w + 3.0 * sigma;
  const int n = 20000;
  const double h = 2.0 * cut / n;
  const auto c = [&](double x) { return Phi((x + 0.5 * w) / sigma) - Phi((x - 0.5 * w) / sigma); };
  double sum = c(-cut) + c(cut);
  for (int i = 1; i < n; ++i) sum += (i % 2 ? 4.0 : 2.0) * c(-cut + i * h);
  return 1.0 - sum * h / 3.0 / w;
}

// ---------------------------------------------------------------------------------------------
// Sum over fragments of a = opacity * w * L: the prefilter is normalised (box (x) Gaussian has the
// box's area), so a ribbon of width w and length L deposits its area, less the tail beyond the
// 3-sigma support (2 Phi(-3 - w / 2 sigma) of it for a thin strand, ~0.2%).
TEST(SegmentRaster, CoverageSumIsOpacityTimesArea) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  struct Case {
    float angle_deg, length, width_texels, sigma;
  };
  const Case cases[] = {{0.0f, 20.0f, 0.1f, 1.0f},  {33.0f, 20.0f, 0.3f, 1.0f},
                        {45.0f, 12.5f, 0.5f, 1.0f}, {77.0f, 31.0f, 0.2f, 0.75f},
                        {90.0f, 9.0f, 0.4f, 2.0f},  {151.0f, 25.0f, 0.25f, 1.5f}};
  const float opacity = 0.6f;
  const int res = 64;
  const float scale = float(res) / (2.0f * 1.06f);  // the frame sets the window (checked below)
  const hs::LightView view = fit_view({}, light, res);
  ASSERT_NEAR(view.texels_per_unit(1.0f), scale, 1e-4f * scale);
  for (const Case& c : cases) {
    SCOPED_TRACE("angle " + std::to_string(c.angle_deg) + " length " + std::to_string(c.length) + " w " +
                 std::to_string(c.width_texels) + " sigma " + std::to_string(c.sigma));
    const float ang = c.angle_deg * float(M_PI) / 180.0f;
    const glm::vec3 dir(std::cos(ang), std::sin(ang), 0.0f);
    // Bound, relative to opacity * w * L, for one placement:
    //  - across, the texel sum of the truncated profile differs from its integral by at most the
    //    profile's value at each cut (phi(3) w / sigma per side; reached by axis-aligned ribbons,
    //    whose texel rows all share one phase);
    //  - along, the same at the two ends, each cut a step of Phi(-3) over a ribbon 2 (w/2 + 3
    //    sigma) texels wide, relative to length L;
    //  - the Gaussian CDF table (3e-6 per lookup, two per factor, relative to a thin strand's
    //    peak coverage ~0.4 w / sigma) and the sum in double.
    // Averaged over an 8 x 8 grid of sub-texel placements, the phase-dependent terms are Riemann
    // sums at 1/8 texel spacing: 8 times smaller.
    const double phase_terms =
        2.0 * phi(3.0) / c.sigma + 4.0 * Phi(-3.0) * (c.width_texels + 6.0 * c.sigma) / c.length;
    const double fixed_terms = 4.0 * 3e-6 / (0.4 * c.width_texels / c.sigma) + 1e-6;
    double mean_ratio = 0.0, tail = 0.0;
    for (int kx = 0; kx < 8; ++kx)
      for (int ky = 0; ky < 8; ++ky) {
        const glm::vec3 offset(0.013f + float(kx) / 8.0f / scale, -0.021f + float(ky) / 8.0f / scale, 0.2f);
        const glm::vec3 p0 = offset - 0.5f * c.length / scale * dir;
        const glm::vec3 p1 =
            p0 + c.length / scale * dir + glm::vec3(0.0f, 0.0f, -0.3f);  // tilt in depth: no effect
        const hs::Strands s = one_strand({p0, p1}, 0.5f * c.width_texels / scale, opacity);
        const hs::LightSample q0 = view.project(p0), q1 = view.project(p1);
        const double L = std::hypot(double(q1.x - q0.x), double(q1.y - q0.y));
        const double w = 2.0 * s.radius[0] * view.texels_per_unit(1.0f);
        ASSERT_NEAR(L, c.length, 1e-3);
        double sum = 0.0;
        std::set<uint32_t> texels;
        for (const Fragment& f : rasterize({&s}, view, c.sigma)) {
          sum += opacity_of(f);
          EXPECT_TRUE(texels.insert(f.texel).second)
              << "texel " << f.texel << " rasterized twice (tile seams?)";
        }
        tail = dropped_tail(w, c.sigma);
        const double ratio = sum / (opacity * w * L);
        EXPECT_NEAR(ratio, 1.0 - tail, phase_terms + fixed_terms) << "placement " << kx << "," << ky;
        mean_ratio += ratio / 64.0;
      }
    std::printf(
        "[ coverage] angle %5.1f L %4.1f w %.2f sigma %.2f: mean sum a / (opacity w L) = %.5f (expected %.5f "
        "+- %.5f)\n",
        c.angle_deg, c.length, c.width_texels, c.sigma, mean_ratio, 1.0 - tail,
        phase_terms / 8.0 + fixed_terms);
    EXPECT_NEAR(mean_ratio, 1.0 - tail, phase_terms / 8.0 + fixed_terms);
  }
}

// The ribbon's footprint is the rectangle -3 sigma <= along <= L + 3 sigma, |across| <= w/2 +
// 3 sigma. Every texel whose centre lies in the inner rectangle at 2.85 sigma gets a fragment
// (there a >= opacity * Phi(-2.85) * (Phi(-2.85) - Phi(-2.85 - w/sigma)) = 3.8e-6 for w = 0.48,
// above the 1e-6 floor), and no fragment lies outside the outer one. The inner rectangle's
// corners are 4.2 sigma from the end points, a texel beyond a circle of radius w/2 + 3 sigma:
// this catches row ranges, spans and tile bins that cut the corners off diagonal ribbons, as
// well as tile seams.
TEST(SegmentRaster, RibbonFootprint) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const int res = 64;
  const float sigma = 1.0f;
  const hs::LightView view = fit_view({}, light, res);
  const float scale = view.texels_per_unit(1.0f);
  int core = 0;
  for (float angle : {0.0f, 12.0f, 45.0f, 60.0f, 89.9f, 90.0f, 135.0f, 200.0f, 271.0f}) {
    // 5 x 5 sub-texel placements per angle, so texel centres land in the corners.
    for (int k = 0; k < 25; ++k) {
      SCOPED_TRACE("angle " + std::to_string(angle) + " placement " + std::to_string(k));
      const float a = angle * float(M_PI) / 180.0f;
      const glm::vec3 dir(std::cos(a), std::sin(a), 0.0f);
      const glm::vec3 centre(0.02f + float(k % 5) / 5.0f / scale, -0.01f + float(k / 5) / 5.0f / scale, 0.0f);
      const glm::vec3 p0 = centre - 0.31f * dir, p1 = centre + 0.32f * dir;  // ~19 texels, across tiles
      const hs::Strands s = one_strand({p0, p1}, 0.24f / scale, 1.0f);       // w = 0.48 texel, opaque
      const hs::LightSample q0 = view.project(p0), q1 = view.project(p1);
      const float ex = q1.x - q0.x, ey = q1.y - q0.y, len = std::hypot(ex, ey), ux = ex / len, uy = ey / len;
      const float hw = s.radius[0] * scale;
      std::set<uint32_t> got;
      for (const Fragment& f : rasterize({&s}, view, sigma)) {
        got.insert(f.texel);
        const float cx = float(f.texel % res) + 0.5f - q0.x, cy = float(f.texel / res) + 0.5f - q0.y;
        const float along = cx * ux + cy * uy, across = std::fabs(cx * uy - cy * ux);
        // 1e-4 texel of slack: the rasterizer computes the same quantities in float from p0.
        EXPECT_GE(along, -3.0f * sigma - 1e-4f);
        EXPECT_LE(along, len + 3.0f * sigma + 1e-4f);
        EXPECT_LE(across, hw + 3.0f * sigma + 1e-4f);
      }
      for (int y = 0; y < res; ++y)
        for (int x = 0; x < res; ++x) {
          const float cx = float(x) + 0.5f - q0.x, cy = float(y) + 0.5f - q0.y;
          const float along = cx * ux + cy * uy, across = std::fabs(cx * uy - cy * ux);
          const float in = 2.85f * sigma;
          if (along >= -in && along <= len + in && across <= hw + in) {
            ++core;
            EXPECT_TRUE(got.count(uint32_t(y * res + x)))
                << "texel " << x << "," << y << " along " << along << " across " << across;
          }
        }
    }
  }
  EXPECT_GT(core, 10000);
}

// Two consecutive collinear segments deposit what one segment of their combined length does,
// texel by texel: the along profiles Phi((L1 - t)/sigma) - Phi(-t/sigma) telescope.
TEST(SegmentRaster, CollinearSegmentsPartitionUnity) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const int res = 64;
  const float sigma = 1.0f;
  const glm::vec3 p0(-0.6f, -0.25f, 0.1f), p2(0.55f, 0.4f, -0.2f);  // ~40 texels, tilted in depth
  for (float split : {0.37f, 0.5f, 0.81f}) {
    SCOPED_TRACE("split " + std::to_string(split));
    const glm::vec3 p1 = p0 + split * (p2 - p0);
    const hs::Strands one = one_strand({p0, p2}, 0.005f, 0.7f);
    const hs::Strands two = one_strand({p0, p1, p2}, 0.005f, 0.7f);
    const hs::LightView view = fit_view({&one}, light, res);
    const auto a1 = opacity_per_texel(rasterize({&one}, view, sigma));
    const auto a2 = opacity_per_texel(rasterize({&two}, view, sigma));
    double s1 = 0.0, s2 = 0.0;
    for (const auto& [t, v] : a1) s1 += v;
    for (const auto& [t, v] : a2) s2 += v;
    // Both pieces are longer than 7 sigma, so near the joint each piece's CDF terms reach the
    // table's clamp (|x| > 4 -> exactly 0 or 1) before the other piece's interior shortcut takes
    // over: the sum is one ribbon up to float rounding (1e-5 relative) and, per texel, up to two
    // fragments under the 1e-6 opacity floor that one piece drops and the other keeps.
    for (const auto& [t, v] : a1) {
      const auto it = a2.find(t);
      const double v2 = it == a2.end() ? 0.0 : it->second;
      EXPECT_NEAR(v2, v, 1e-5 * v + 2e-6) << "texel " << t;
    }
    for (const auto& [t, v] : a2) EXPECT_TRUE(a1.count(t) || v < 2e-6) << "texel " << t;
    EXPECT_NEAR(s2, s1, 1e-5 * s1);
  }
}

// Short segments (shorter than the 3-sigma support on each side) still tile the strand, up to
// the slivers of tail that pieces more than 3 sigma away drop. Measured per texel and in total.
TEST(SegmentRaster, ShortSegmentsPartitionUnityWithinTail) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const int res = 64;
  const float sigma = 1.0f;
  const glm::vec3 p0(-0.6f, -0.25f, 0.1f), p_end(0.55f, 0.4f, -0.2f);
  std::vector<glm::vec3> pts;
  const int n_seg = 25;  // ~1.7 texels per segment
  for (int i = 0; i <= n_seg; ++i) pts.push_back(p0 + (float(i) / float(n_seg)) * (p_end - p0));
  const hs::Strands one = one_strand({p0, p_end}, 0.005f, 0.7f);
  const hs::Strands many = one_strand(pts, 0.005f, 0.7f);
  const hs::LightView view = fit_view({&one}, light, res);
  const auto a1 = opacity_per_texel(rasterize({&one}, view, sigma));
  const auto am = opacity_per_texel(rasterize({&many}, view, sigma));
  const hs::LightSample q0 = view.project(p0), q1 = view.project(p_end);
  const double ex = q1.x - q0.x, ey = q1.y - q0.y, len = std::hypot(ex, ey);
  const double hw = one.radius[0] * view.texels_per_unit(1.0f);
  double s1 = 0.0, sm = 0.0, budget = 0.0, worst = 0.0;
  for (const auto& [t, v] : a1) s1 += v;
  for (const auto& [t, v] : am) sm += v;
  for (const auto& [t, v] : a1) {
    const auto it = am.find(t);
    const double vm = it == am.end() ? 0.0 : it->second;
    // Along the strand, the pieces' profiles Phi((e_k - x)/sigma) - Phi((s_k - x)/sigma)
    // telescope to the whole strand's, less what the pieces dropped beyond their support held: at
    // most Phi(-3) on each side of the texel. So the texel is off by at most 2 Phi(-3) times its
    // across coverage c(across) times the opacity, plus the table error of the extra CDF lookups
    // (3e-6 each, two per piece, ~8 pieces within reach) and two fragments under the 1e-6 floor.
    const double cx = double(t % res) + 0.5 - q0.x, cy = double(t / res) + 0.5 - q0.y;
    const double across = std::fabs(cx * ey / len - cy * ex / len);
    const double c = Phi((hw - across) / sigma) - Phi((-hw - across) / sigma);
    const double bound = 2.0 * Phi(-3.0) * 0.7 * c + 0.7 * 8.0 * 2.0 * 3e-6 * c + 2e-6;
    EXPECT_NEAR(vm, v, bound) << "texel " << t;
    budget += bound;
    worst = std::max(worst, std::fabs(vm - v) / v);
  }
  std::printf(
      "[ joints  ] 25 short segments vs 1: total %.6f vs %.6f (%.2e relative), worst texel %.2e relative\n",
      sm, s1, (sm - s1) / s1, worst);
  EXPECT_NEAR(sm, s1, budget);
  EXPECT_LT(std::fabs(sm - s1), 1e-3 * s1);  // in all, under 0.1% of the strand's coverage
}

// ---------------------------------------------------------------------------------------------
// Degenerate strands: zero-length and end-on segments, one-point and empty strands deposit
// nothing, and a scene of nothing but those is refused.
TEST(SegmentRaster, DegenerateStrandsProduceNoFragments) {
  const hs::Light light = hs_test::sun({0.0f, 0.0f, -1.0f});
  const int res = 64;
  const glm::vec3 a(-0.3f, 0.1f, 0.0f), b(0.4f, -0.2f, 0.1f);
  const hs::Strands good = one_strand({a, b}, 0.005f, 0.8f);
  const hs::LightView view = fit_view({&good}, light, res);
  const std::vector<Fragment> reference = rasterize({&good}, view, 1.0f);
  ASSERT_GT(reference.size(), 100u);

  hs::Strands degenerate;
  hs_test::add_strand(degenerate, {}, 0.005f, 0.8f);                                          // no points
  hs_test::add_strand(degenerate, {{0.2f, 0.2f, 0.0f}}, 0.005f, 0.8f);                        // one point
  hs_test::add_strand(degenerate, {{0.1f, -0.5f, 0.2f}, {0.1f, -0.5f, 0.2f}}, 0.005f, 0.8f);  // zero length
  hs_test::add_strand(degenerate, {{-0.5f, 0.5f, 0.5f}, {-0.5f, 0.5f, -0.5f}}, 0.005f,
                      0.8f);  // along the light
  ASSERT_NO_THROW(hs::validate(degenerate, "test"));
  EXPECT_EQ(degenerate.segment_count(), 2u);
  EXPECT_TRUE(rasterize({&degenerate}, view, 1.0f).empty());

  // Mixed with a good strand (before and after it), they change nothing: the same fragments.
  hs::Strands mixed = degenerate;
  hs_test::append(mixed, good);
  hs_test::append(mixed, degenerate);
  const std::vector<Fragment> got = rasterize({&mixed}, view, 1.0f);
  ASSERT_EQ(got.size(), reference.size());
  for (size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].texel, reference[i].texel);
    EXPECT_EQ(got[i].depth, reference[i].depth);
    EXPECT_EQ(got[i].b, reference[i].b);
  }
  // A zero-length first segment of a strand leaves the rest of the strand as it was.
  const hs::Strands lead = one_strand({a, a, b}, 0.005f, 0.8f);
  EXPECT_EQ(rasterize({&lead}, view, 1.0f).size(), reference.size());

  // Only empty and one-point strands: no segments at all, refused with a message.
  hs::Strands none;
  hs_test::add_strand(none, {}, 0.005f, 0.8f);
  hs_test::add_strand(none, {{0.2f, 0.2f, 0.0f}}, 0.005f, 0.8f);
  try {
    SegmentRaster r({&none}, view, hs_test::settings(res), kMemory);
    ADD_FAILURE() << "a scene without segments was accepted";
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("segment"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------
// Depth: under a sun, a fragment's depth is the segment's depth at the texel centre's nearest
// point, d0 + clamp(along / L, 0, 1) (d1 - d0): linear along the ribbon, constant across it.
TEST(SegmentRaster, OrthographicDepthIsLinear) {
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.2f, -0.1f, -1.0f)));
  const int res = 64;
  const glm::vec3 p0(-0.5f, -0.3f, 0.6f), p1(0.45f, 0.35f, -0.7f);
  const hs::Strands s = one_strand({p0, p1}, 0.004f, 0.8f);
  const hs::LightView view = fit_view({&s}, light, res);
  ASSERT_FALSE(view.perspective());
  const hs::LightSample q0 = view.project(p0), q1 = view.project(p1);
  ASSERT_GT(std::fabs(q1.depth - q0.depth), 0.3f);  // a real depth range along the segment
  const float ex = q1.x - q0.x, ey = q1.y - q0.y, len = std::hypot(ex, ey), ux = ex / len, uy = ey / len;
  const std::vector<Fragment> frags = rasterize({&s}, view, 1.0f);
  ASSERT_GT(frags.size(), 200u);
  int before = 0, after = 0;
  for (const Fragment& f : frags) {
    const float cx = float(f.texel % res) + 0.5f - q0.x, cy = float(f.texel / res) + 0.5f - q0.y;
    const float t = std::min(std::max((cx * ux + cy * uy) / len, 0.0f), 1.0f);
    before += t == 0.0f, after += t == 1.0f;
    // Depths are in [0, 1]; a handful of float operations: 1e-6.
    EXPECT_NEAR(f.depth, q0.depth + t * (q1.depth - q0.depth), 1e-6f) << "texel " << f.texel;
  }
  EXPECT_GT(before, 0);  // the prefilter reaches past both ends, where depth clamps to the end's
  EXPECT_GT(after, 0);
}

// Under a perspective light, depth is perspective-correct: the depth of the world point on the
// segment that projects to the texel centre's nearest point (found here by bisection on the
// world segment, through LightView::project only).
TEST(SegmentRaster, PerspectiveDepthIsPerspectiveCorrect) {
  const hs::Light light = hs_test::point_light({0.3f, -0.2f, 3.0f});
  const int res = 64;
  const glm::vec3 p0(-0.5f, -0.3f, 0.8f), p1(0.45f, 0.35f, -0.9f);  // 2.2 .. 3.9 from the light
  const hs::Strands s = one_strand({p0, p1}, 0.004f, 0.8f);
  const hs::LightView view = fit_view({&s}, light, res);
  ASSERT_TRUE(view.perspective());
  const hs::LightSample q0 = view.project(p0), q1 = view.project(p1);
  const float ex = q1.x - q0.x, ey = q1.y - q0.y, len = std::hypot(ex, ey), ux = ex / len, uy = ey / len;
  const auto screen_t = [&](float u) {  // screen parameter of world point p0 + u (p1 - p0)
    const hs::LightSample q = view.project(p0 + u * (p1 - p0));
    return ((q.x - q0.x) * ux + (q.y - q0.y) * uy) / len;
  };
  const std::vector<Fragment> frags = rasterize({&s}, view, 1.0f);
  ASSERT_GT(frags.size(), 150u);
  double worst = 0.0, worst_linear = 0.0;
  for (const Fragment& f : frags) {
    const float cx = float(f.texel % res) + 0.5f - q0.x, cy = float(f.texel / res) + 0.5f - q0.y;
    const float t = std::min(std::max((cx * ux + cy * uy) / len, 0.0f), 1.0f);
    float lo = 0.0f, hi = 1.0f;
    for (int i = 0; i < 40; ++i) {
      const float mid = 0.5f * (lo + hi);
      (screen_t(mid) < t ? lo : hi) = mid;
    }
    const float expected = view.project(p0 + 0.5f * (lo + hi) * (p1 - p0)).depth;
    // Float projection and bisection to float resolution: 1e-5 in normalised depth.
    EXPECT_NEAR(f.depth, expected, 1e-5f) << "texel " << f.texel << " t " << t;
    worst = std::max(worst, double(std::fabs(f.depth - expected)));
    worst_linear = std::max(worst_linear, double(std::fabs(q0.depth + t * (q1.depth - q0.depth) - expected)));
  }
  // Screen-linear interpolation would be off by far more: the test can tell the two apart.
  EXPECT_GT(worst_linear, 100.0 * std::max(worst, 1e-6));
}

}  // namespace
