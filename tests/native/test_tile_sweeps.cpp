// The sweeps vectorized across texels (cpu/tile_sweeps.h) against the scalar loops they replace:
// every map float for float, on every Highway target this CPU runs, for the methods that use them
// (dc, dc-fused, dom, dc-plus, uniform with 2 K bins), K = 4 (the unrolled kernels), 8 and 3 (the general ones, with
// clusters masked per texel), orthographic and perspective, kept tiles and band fallbacks.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "cpu/cpu_backend.h"
#include "cpu/tile_program.h"
#include "cpu/tile_raster_simd.h"
#include "cpu/tile_sweeps.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;
using hs::VisibilityMap;

bool same_floats(const VisibilityMap& a, const VisibilityMap& b) {
  return a.texels.size() == b.texels.size() &&
         std::memcmp(a.texels.data(), b.texels.data(), a.texels.size() * sizeof(float)) == 0;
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
        hs::BuildRequest req;
        req.hair = {&cloud};
        req.light = light;
        req.settings = hs_test::settings(128, 1.0f);
        req.settings.clusters = K;
        req.settings.dom_layers = K;
        req.settings.dcplus_clusters = K;
        req.settings.uniform_bins = 2 * K;
        // dc-plus's occupancy cells: the default front cells at K 4 and 8, equal cells at K 3.
        if (K == 3) req.settings.dcplus_occupancy = 1;
        req.method = m;
        SCOPED_TRACE(std::string(hs::method_name(m)) + " K " + std::to_string(K) +
                     (light.type == hs::LightType::Sun ? ", sun" : ", point light"));
        hs::cpu::sweeps::set_enabled(false);
        const VisibilityMap scalar = hs::cpu::build_visibility(req, &scratch);
        const VisibilityMap scalar_bands = hs::cpu::build_visibility(req, &tiny);
        ASSERT_GT(scalar_bands.stats.fallback_tiles, 0u);
        ASSERT_TRUE(same_floats(scalar, scalar_bands));
        fragments += scalar.stats.fragments;
        hs::cpu::sweeps::set_enabled(true);
        for (int64_t target : hs::cpu::simd_raster_targets()) {
          hs::cpu::force_simd_raster_target(target);
          SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(target));
          EXPECT_TRUE(same_floats(scalar, hs::cpu::build_visibility(req, &scratch)));
          EXPECT_TRUE(same_floats(scalar, hs::cpu::build_visibility(req, &tiny)));
          ++compared;
        }
        hs::cpu::force_simd_raster_target(0);
      }
    }
  }
  hs::cpu::sweeps::set_enabled(was_enabled);
  EXPECT_GT(fragments, 100000u);
  EXPECT_GE(compared, 30);
}

}  // namespace
