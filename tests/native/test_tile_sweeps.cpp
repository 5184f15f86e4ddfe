// The sweeps vectorized across texels (cpu/tile_sweeps.h) against the scalar loops they replace:
// every map float for float, on every Highway target this CPU runs, for the methods that use them
// (dc, dc-fused, dom, dc-plus, uniform with 2 K bins), K = 4 (the unrolled kernels), 8 and 3 (the general ones, with
// clusters masked per texel), orthographic and perspective, kept tiles and band fallbacks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "cpu/cpu_backend.h"
#include "cpu/tile_program.h"
#include "cpu/tile_raster_simd.h"
#include "cpu/tile_sweeps.h"
#include "shadow/method.h"
#include "shadow/texel_math.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;
using hs::VisibilityMap;

bool same_floats(const VisibilityMap& a, const VisibilityMap& b) {
  return a.texels.size() == b.texels.size() &&
         std::memcmp(a.texels.data(), b.texels.data(), a.texels.size() * sizeof(float)) == 0;
}

// The vectorized sweeps on every compiled Highway target against the scalar loops' map, with the
// full scratch and with one so small that dense tiles go through bands. Returns the targets compared.
int expect_every_target_matches(const VisibilityMap& scalar, const hs::BuildRequest& req,
                                hs::cpu::TileScratch& scratch, hs::cpu::TileScratch& tiny) {
  hs::cpu::sweeps::set_enabled(true);
  int compared = 0;
  for (int64_t target : hs::cpu::simd_raster_targets()) {
    hs::cpu::force_simd_raster_target(target);
    SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(target));
    EXPECT_TRUE(same_floats(scalar, hs::cpu::build_visibility(req, &scratch)));
    EXPECT_TRUE(same_floats(scalar, hs::cpu::build_visibility(req, &tiny)));
    ++compared;
  }
  hs::cpu::force_simd_raster_target(0);
  return compared;
}

// The request that builds `hair` under `light` with method m at 128^2, K clusters (dc) or layers (dom).
hs::BuildRequest method_request(const hs::Strands& hair, const hs::Light& light, Method m, int K) {
  hs::BuildRequest req;
  req.hair = {&hair};
  req.light = light;
  req.settings = hs_test::settings(128, 1.0f);
  req.settings.clusters = K;
  req.settings.dom_layers = K;
  req.method = m;
  return req;
}

TEST(TileSweeps, SimdMatchesScalarLoops) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 41, 0.005f, 0.5f);
  const std::vector<hs::Light> lights = {hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.1f, -1.0f))),
                                         hs_test::point_light(glm::vec3(-1.0f, -1.2f, 1.7f))};
  hs::cpu::TileScratch scratch;
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));  // dense tiles go through bands
  const bool was_enabled = hs::cpu::sweeps::enabled();
  uint64_t fragments = 0;
  int compared = 0;
  for (const hs::Light& light : lights) {
    for (Method m : {Method::Dc, Method::DcFused, Method::Dom, Method::DcPlus, Method::Uniform}) {
      for (int K : {4, 8, 3}) {
        hs::BuildRequest req = method_request(cloud, light, m, K);
        req.settings.dcplus_clusters = K;
        req.settings.uniform_bins = 2 * K;
        // dc-plus's occupancy cells: the default front cells at K 4 and 8, equal cells at K 3.
        if (K == 3) req.settings.dcplus_occupancy = 1;
        SCOPED_TRACE(std::string(hs::method_name(m)) + " K " + std::to_string(K) +
                     (light.type == hs::LightType::Sun ? ", sun" : ", point light"));
        hs::cpu::sweeps::set_enabled(false);
        const VisibilityMap scalar = hs::cpu::build_visibility(req, &scratch);
        const VisibilityMap scalar_bands = hs::cpu::build_visibility(req, &tiny);
        ASSERT_GT(scalar_bands.stats.fallback_tiles, 0u);
        ASSERT_TRUE(same_floats(scalar, scalar_bands));
        fragments += scalar.stats.fragments;
        compared += expect_every_target_matches(scalar, req, scratch, tiny);
      }
    }
  }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GT(fragments, 100000u);
  EXPECT_GE(compared, 30);
}

// dc's and dc-fused's per-texel steps done in the sweeps' registers (sweeps::dc_means ...,
// K = 4 and 8) with centres moved toward the light (init_scale 0.25, the paper's variant), where
// more clusters come out empty and more fragments fall outside every bin than with uniform centres.
TEST(TileSweeps, DcStepsInRegistersMatchScalarLoops) {
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 47, 0.005f, 0.5f);
  const std::vector<hs::Light> lights = {hs_test::sun(glm::normalize(glm::vec3(-0.3f, 0.2f, -1.0f))),
                                         hs_test::point_light(glm::vec3(1.1f, -0.9f, 1.6f))};
  hs::cpu::TileScratch scratch;
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));
  const bool was_enabled = hs::cpu::sweeps::enabled();
  int compared = 0;
  for (const hs::Light& light : lights)
    for (Method m : {Method::Dc, Method::DcFused})
      for (int K : {4, 8}) {
        ASSERT_TRUE(hs::cpu::sweeps::dc_kernels(K));
        hs::BuildRequest req;
        req.hair = {&cloud};
        req.light = light;
        req.settings = hs_test::settings(128, 1.0f);
        req.settings.clusters = K;
        req.settings.init_scale = 0.25f;
        req.method = m;
        SCOPED_TRACE(std::string(hs::method_name(m)) + " K " + std::to_string(K) +
                     (light.type == hs::LightType::Sun ? ", sun" : ", point light"));
        hs::cpu::sweeps::set_enabled(false);
        const VisibilityMap scalar = hs::cpu::build_visibility(req, &scratch);
        ASSERT_GT(scalar.stats.fragments, 50000u);
        compared += expect_every_target_matches(scalar, req, scratch, tiny);
      }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 8);
}

// One of dc-plus's choices, and the request that builds `hair` under `light` with it at 128^2.
struct DcPlusChoice {
  int init, slices, lloyd, reconstruction, storage, occupancy;
};
hs::BuildRequest dcplus_request(const hs::Strands& hair, const hs::Light& light, int K, const DcPlusChoice& c) {
  hs::BuildRequest req;
  req.hair = {&hair};
  req.light = light;
  req.settings = hs_test::settings(128, 1.0f);
  req.settings.dcplus_clusters = K;
  req.settings.dcplus_init = c.init;
  req.settings.dcplus_init_slices = c.slices;
  req.settings.dcplus_lloyd_steps = c.lloyd;
  req.settings.dcplus_reconstruction = c.reconstruction;
  req.settings.dcplus_storage = c.storage;
  req.settings.dcplus_occupancy = c.occupancy;
  req.method = Method::DcPlus;
  return req;
}
std::string describe(int K, const DcPlusChoice& c) {
  return "K " + std::to_string(K) + " init " + std::to_string(c.init) + " slices " + std::to_string(c.slices) +
         " lloyd " + std::to_string(c.lloyd) + " reconstruction " + std::to_string(c.reconstruction) + " storage " +
         std::to_string(c.storage) + " occupancy " + std::to_string(c.occupancy);
}

// dc-plus's vectorized passes (range with slices, quantile centres, the Lloyd steps with the update
// fused) against its scalar loops over its choices, each varied from the default and some together:
// uniform and quantile centres with 4, 17 and 64 slices, 1 to 3 Lloyd steps, ramp and Gaussian,
// fp32 and q16, with and without occupancy bits; K = 8 (unrolled), 4 and 3.
TEST(TileSweeps, DcPlusChoicesSimdMatchScalarLoops) {
  const hs::Strands cloud = hs_test::make_cloud(400, 16, 43, 0.005f, 0.5f);
  const std::vector<hs::Light> lights = {hs_test::sun(glm::normalize(glm::vec3(-0.3f, 0.2f, -1.0f))),
                                         hs_test::point_light(glm::vec3(1.0f, -1.1f, 1.6f))};
  const std::vector<DcPlusChoice> choices = {
      {1, 64, 2, 1, 1, 1}, {0, 64, 2, 1, 1, 1}, {1, 4, 2, 1, 1, 1}, {1, 17, 2, 1, 1, 1}, {1, 64, 1, 1, 1, 1},
      {1, 64, 3, 1, 1, 1}, {1, 64, 2, 0, 1, 1}, {1, 64, 2, 1, 0, 1}, {1, 64, 2, 1, 1, 0}, {0, 64, 3, 0, 0, 0},
      {1, 17, 1, 0, 0, 1}};
  hs::cpu::TileScratch scratch;
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));  // dense tiles go through bands
  const bool was_enabled = hs::cpu::sweeps::enabled();
  int compared = 0;
  for (size_t li = 0; li < lights.size(); ++li) {
    for (const DcPlusChoice& c : choices) {
      for (int K : {8, 4, 3}) {
        if (li == 1 && K != 8) continue;  // the point light: the default K only
        const hs::BuildRequest req = dcplus_request(cloud, lights[li], K, c);
        SCOPED_TRACE(describe(K, c) + (li == 0 ? ", sun" : ", point light"));
        hs::cpu::sweeps::set_enabled(false);
        const VisibilityMap scalar = hs::cpu::build_visibility(req, &scratch);
        ASSERT_GT(scalar.stats.fragments, 10000u);
        compared += expect_every_target_matches(scalar, req, scratch, tiny);
      }
    }
  }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 44);
}

// A sparse cloud with two dense sheets over part of it: texels on a sheet hold tens of fragments,
// their neighbours off it a few, so that ordering a tile's texels by count really permutes them.
hs::Strands cloud_under_sheets() {
  hs::Strands hair = hs_test::make_cloud(300, 16, 53, 0.005f, 0.5f);
  hs_test::append(hair, hs_test::make_sheet(0.3f, 0.35f, 0.002f, 0.002f, 0.3f, 0.25f));
  hs_test::append(hair, hs_test::make_sheet(0.1f, 0.2f, 0.0015f, 0.002f, 0.4f, 0.5f));
  return hair;
}

// The scalar loops' map of `req` (dense enough, with band fallbacks) against every target's.
void expect_slot_order_matches(const hs::BuildRequest& req, hs::cpu::TileScratch& scratch,
                               hs::cpu::TileScratch& tiny, int& compared) {
  hs::cpu::sweeps::set_enabled(false);
  const VisibilityMap scalar = hs::cpu::build_visibility(req, &scratch);
  ASSERT_GT(scalar.stats.fragments, 50000u);
  ASSERT_GT(hs::cpu::build_visibility(req, &tiny).stats.fallback_tiles, 0u);
  compared += expect_every_target_matches(scalar, req, scratch, tiny);
}

// dc-plus's sweeps with the texels in lanes by fragment count (TileContext::runs(true): the
// per-texel state in slot order, the pack's words put back in texel order) against the scalar
// loops, where a tile's texels have very different counts so that the order really permutes: a
// sparse cloud with a dense sheet over part of it (texels on the sheet hold tens of fragments,
// their neighbours off it a few). 3 Lloyd steps, K = 8, 4, 3, with and without bits, ramp and
// Gaussian, quantile and uniform centres, kept tiles and bands.
TEST(TileSweeps, DcPlusSlotOrderMatchesScalarLoops) {
  const hs::Strands hair = cloud_under_sheets();
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.1f, 0.05f, -1.0f)));
  const std::vector<DcPlusChoice> choices = {
      {1, 64, 3, 1, 1, 2}, {1, 64, 3, 1, 1, 0}, {1, 64, 3, 0, 1, 1}, {0, 64, 3, 1, 1, 2}, {1, 64, 1, 1, 1, 2}};
  hs::cpu::TileScratch scratch;
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));
  const bool was_enabled = hs::cpu::sweeps::enabled();
  int compared = 0;
  for (const DcPlusChoice& c : choices)
    for (int K : {8, 4, 3}) {
      const hs::BuildRequest req = dcplus_request(hair, light, K, c);
      SCOPED_TRACE(describe(K, c));
      ASSERT_NO_FATAL_FAILURE(expect_slot_order_matches(req, scratch, tiny, compared));
    }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 15);
}

// dc's and dc-fused's sweeps with the texels in lanes by fragment count (their per-texel state in
// slot order, the map written at the texel) against the scalar loops, on the scene of
// DcPlusSlotOrderMatchesScalarLoops where the order really permutes: K = 4 and 8 (the steps in
// registers) and 3 (the general sweeps with the scalar steps between), uniform centres and
// centres moved toward the light, kept tiles and bands.
TEST(TileSweeps, DcSlotOrderMatchesScalarLoops) {
  const hs::Strands hair = cloud_under_sheets();
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.1f, 0.05f, -1.0f)));
  hs::cpu::TileScratch scratch;
  hs::cpu::TileScratch tiny(size_t(hs::cpu::kTileTexels));
  const bool was_enabled = hs::cpu::sweeps::enabled();
  int compared = 0;
  for (Method m : {Method::Dc, Method::DcFused})
    for (int K : {4, 8, 3})
      for (float init_scale : {1.0f, 0.25f}) {
        hs::BuildRequest req = method_request(hair, light, m, K);
        req.settings.init_scale = init_scale;
        SCOPED_TRACE(std::string(hs::method_name(m)) + " K " + std::to_string(K) + " init_scale " +
                     std::to_string(init_scale));
        ASSERT_NO_FATAL_FAILURE(expect_slot_order_matches(req, scratch, tiny, compared));
      }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 12);
}

// The vectorized q16 pack against texel::dcplus_pack texel by texel, on every target, with weights
// at fp16's edges (ties to even, subnormal halves, the largest half, the tie to inf, inf, NaN),
// empty texels, texels with z_min = z_max, and means and spreads clamped at both ends.
TEST(TileSweeps, DcPlusPackMatchesScalarKernel) {
  const int T = hs::cpu::kTileTexels;
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> weights = {0.0f, 1.0f, 0.1f, 1.0f + 1.0f / 2048.0f, 1.0f + 3.0f / 2048.0f,
                                      6.1035156e-05f, 6.0e-05f, 2.98e-08f, 2.9802322e-08f, 5.96e-08f,
                                      3.0e-06f, 65504.0f, 65519.0f, 65520.0f, 1.0e6f, inf, -0.5f, -3.0e-06f,
                                      std::numeric_limits<float>::quiet_NaN(), 1.0e-20f, 0.7f, 12.25f};
  const bool was_enabled = hs::cpu::sweeps::enabled();
  int compared = 0;
  for (int K : {8, 5, 1}) {
    for (bool occupancy : {true, false}) {
      const uint32_t format = HS_DCPLUS_Q16 | (occupancy ? HS_DCPLUS_OCCUPANCY : 0u);
      const int stride = HS_DCPLUS_STRIDE(K, format);
      std::vector<float> z_min(T), z_max(T), clusters(size_t(T) * 3 * K);
      std::vector<uint32_t> bits(2 * T);
      for (int l = 0; l < T; ++l) {
        z_min[l] = 0.3f + 0.001f * float(l % 7);
        z_max[l] = l % 11 == 3 ? z_min[l] : z_min[l] + 0.01f * float(1 + l % 5);
        if (l % 13 == 5) z_min[l] = float(HS_NO_FRAGMENT_DEPTH), z_max[l] = -1.0f;  // no fragment
        for (int k = 0; k < K; ++k) {
          float* c = clusters.data() + size_t(l) * 3 * K;
          c[k] = z_min[l] + (z_max[l] - z_min[l]) * (float((l + k) % 9) - 1.0f) / 6.0f;  // below, inside, above
          c[K + k] = 0.002f * float((l * 3 + k) % 6);
          c[2 * K + k] = weights[size_t(l * K + k) % weights.size()];
        }
        bits[2 * l] = 0x9e3779b9u * uint32_t(l + 1), bits[2 * l + 1] = 0x85ebca6bu * uint32_t(l + 7);
      }
      std::vector<uint32_t> expected(size_t(T) * stride);
      for (int l = 0; l < T; ++l) {
        hs::texel::DcPlusTexel t{};
        t.z_min = z_min[l], t.z_max = z_max[l];
        const float* c = clusters.data() + size_t(l) * 3 * K;
        for (int k = 0; k < K; ++k) t.mu[k] = c[k], t.sigma[k] = c[K + k], t.W[k] = c[2 * K + k];
        t.bits_lo = bits[2 * l], t.bits_hi = bits[2 * l + 1];
        uint32_t words[3 * hs::texel::kMaxK + 4];
        hs::texel::dcplus_pack(t, K, format, words);
        std::copy(words, words + stride, expected.begin() + size_t(l) * stride);
      }
      // The inputs in slot order, slot s holding texel texel_of[s] (a bijection: 37 is odd): the
      // words of slot s must land at that texel's place.
      std::vector<uint8_t> texel_of(T);
      for (int l = 0; l < T; ++l) texel_of[size_t(l)] = uint8_t((l * 37 + 11) % T);
      std::vector<uint32_t> expected_permuted(expected.size());
      for (int l = 0; l < T; ++l)
        std::copy(expected.begin() + size_t(l) * stride, expected.begin() + size_t(l + 1) * stride,
                  expected_permuted.begin() + size_t(texel_of[size_t(l)]) * stride);
      hs::cpu::sweeps::set_enabled(true);
      for (int64_t target : hs::cpu::simd_raster_targets()) {
        hs::cpu::force_simd_raster_target(target);
        for (bool permuted : {false, true}) {
          SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(target) + ", K " + std::to_string(K) +
                       (occupancy ? ", bits" : "") + (permuted ? ", slot order" : ""));
          std::vector<uint32_t> words(size_t(T) * stride, 0xdeadbeefu);
          hs::cpu::sweeps::dcplus_pack_q16(z_min.data(), z_max.data(), clusters.data(), bits.data(), K, occupancy,
                                           words.data(), permuted ? texel_of.data() : nullptr);
          const std::vector<uint32_t>& want = permuted ? expected_permuted : expected;
          for (size_t i = 0; i < words.size(); ++i)
            ASSERT_EQ(words[i], want[i]) << "texel " << i / size_t(stride) << " word " << i % size_t(stride);
          ++compared;
        }
      }
      hs::cpu::force_simd_raster_target(0);
    }
  }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 12);
}

// dc-plus's depth-range pass (sweeps::range_and_slices) against the scalar loop's per-texel
// min, max, largest b and 64-slice histogram, on every target, interleaved and grouped: vectors
// whose texels span a few slices (the register sums), most of the 64 (the gather and scatter,
// with runs of fragments in one slice, which the scatter's look-ahead reuses), a NaN depth, texels
// without fragments. Compared: the slices [j_lo, j_hi] of each vector, the ones the centres read.
TEST(TileSweeps, DcPlusRangeAndSlicesMatchScalarLoop) {
  const int T = hs::cpu::kTileTexels, N = 64;
  std::vector<uint32_t> begin(T + 1, 0);
  std::vector<float> depth, b;
  uint32_t seed = 12345u;
  const auto next = [&] { return seed = seed * 1664525u + 1013904223u; };
  const auto unit = [&] { return float(next() >> 8) / 16777216.0f; };
  for (int l = 0; l < T; ++l) {
    const int kind = (l / 16) % 4;  // by vector of 16 texels: narrow, wide, wide with runs, mixed
    const uint32_t count = l % 9 == 4 ? 0u : next() % 40u;
    const float base = 0.2f + 0.05f * float(l % 5);
    float d = unit();
    for (uint32_t j = 0; j < count; ++j) {
      if (kind == 0) d = base + 0.1f * unit();                // a few slices
      else if (kind == 1) d = unit();                          // any slice
      else if (kind == 2 && next() % 3 == 0) d = unit();       // runs of one depth
      else if (kind == 3) d = next() % 2 ? unit() : base;
      if (l == 77 && j == 3) d = std::numeric_limits<float>::quiet_NaN();
      depth.push_back(d);
      b.push_back(0.01f + unit());
    }
    begin[l + 1] = uint32_t(depth.size());
  }
  // The scalar loop (dc_plus_program.cpp), texel by texel.
  std::vector<float> lo(T), hi(T), top(T), hist(size_t(T) * N, 0.0f);
  for (int l = 0; l < T; ++l) {
    float mn = HS_NO_FRAGMENT_DEPTH, mx = -1.0f, tb = 0.0f;
    for (uint32_t i = begin[l]; i < begin[l + 1]; ++i) {
      mn = std::min(mn, depth[i]), mx = std::max(mx, depth[i]), tb = std::max(tb, b[i]);
      hist[size_t(l) * N + size_t(hs::texel::uniform_bin(0.0f, 1.0f, N, depth[i]))] += b[i];
    }
    lo[l] = mn, hi[l] = mx, top[l] = tb;
  }
  const bool was_enabled = hs::cpu::sweeps::enabled();
  hs::cpu::sweeps::set_enabled(true);
  int compared = 0;
  for (int64_t target : hs::cpu::simd_raster_targets()) {
    hs::cpu::force_simd_raster_target(target);
    const int L = hs::cpu::sweeps::lanes();
    // The interleaved layout: fragment j of the texel in lane i of vector v at (row[v] + j) L + i.
    std::vector<uint32_t> row(size_t(T / L));
    std::vector<float> depth_i, b_i;
    for (int v = 0, at = 0; v < T / L; ++v) {
      uint32_t most = 0;
      for (int i = 0; i < L; ++i) most = std::max(most, begin[v * L + i + 1] - begin[v * L + i]);
      row[size_t(v)] = uint32_t(at);
      depth_i.resize(size_t(at + int(most)) * L, 0.5f), b_i.resize(depth_i.size(), 0.5f);
      for (int i = 0; i < L; ++i)
        for (uint32_t j = 0; j < begin[v * L + i + 1] - begin[v * L + i]; ++j) {
          depth_i[(size_t(at) + j) * L + i] = depth[begin[v * L + i] + j];
          b_i[(size_t(at) + j) * L + i] = b[begin[v * L + i] + j];
        }
      at += int(most);
    }
    for (bool interleaved : {true, false}) {
      SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(target) + (interleaved ? ", interleaved" : ", grouped"));
      hs::cpu::TexelRuns runs;
      runs.begin = begin.data();
      runs.depth = interleaved ? depth_i.data() : depth.data();
      runs.b = interleaved ? b_i.data() : b.data();
      runs.lanes = interleaved ? L : 0;
      runs.row = interleaved ? row.data() : nullptr;
      std::vector<float> z_min(T, 7.0f), z_max(T, 7.0f), b_max(T, 7.0f), slices(size_t(T) * N, 7.0f);
      hs::cpu::sweeps::range_and_slices(runs, z_min.data(), z_max.data(), b_max.data(), N, slices.data());
      for (int v = 0; v < T / L; ++v) {
        int j_lo = N, j_hi = -1;
        for (int l = v * L; l < (v + 1) * L; ++l) {
          ASSERT_EQ(std::memcmp(&z_min[l], &lo[l], 4), 0) << "texel " << l;
          ASSERT_EQ(std::memcmp(&z_max[l], &hi[l], 4), 0) << "texel " << l;
          ASSERT_EQ(std::memcmp(&b_max[l], &top[l], 4), 0) << "texel " << l;
          if (!(hi[l] >= lo[l])) continue;
          j_lo = std::min(j_lo, hs::texel::uniform_bin(0.0f, 1.0f, N, lo[l]));
          j_hi = std::max(j_hi, hs::texel::uniform_bin(0.0f, 1.0f, N, hi[l]));
        }
        for (int l = v * L; l < (v + 1) * L; ++l) {
          if (!(hi[l] >= lo[l])) continue;
          for (int j = j_lo; j <= j_hi; ++j)
            ASSERT_EQ(std::memcmp(&slices[size_t(j) * T + size_t(l)], &hist[size_t(l) * N + size_t(j)], 4), 0)
                << "texel " << l << " slice " << j;
        }
      }
      ++compared;
    }
  }
  hs::cpu::force_simd_raster_target(0);
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GE(compared, 2);
}

}  // namespace
