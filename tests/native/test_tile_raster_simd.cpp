// The SIMD tile rasterizer (cpu/tile_raster_simd.cpp) against the scalar reference
// (rasterize_tile_into_scalar): the same fragments, bit for bit and in the same order, for every
// Highway target compiled in that this CPU runs, narrow and wide, on random segments of every
// shape and on the Sintel groom; and the same overflow answer when a tile does not fit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "cpu/segment_raster.h"
#include "cpu/tile_fragments.h"
#include "cpu/tile_raster_simd.h"
#include "io/hair_files.h"
#include "test_scenes.h"

namespace {

using hs::cpu::ProjectedPoint;
using hs::cpu::SegmentRaster;
using hs::cpu::TileFragments;

constexpr uint64_t kMemory = uint64_t(1) << 30;

// The SIMD form on one tile against the reference's result for it (`scalar`, which returned
// `fits_scalar`): the same answer, and when it fits the same arrays, to the byte. Returns the
// tile's fragment count (0 when it did not fit or differed).
size_t expect_same_tile(const SegmentRaster& raster, uint32_t tile, const TileFragments& scalar, bool fits_scalar,
                        TileFragments& simd) {
  const bool fits_simd = hs::cpu::rasterize_tile_into_simd(raster, tile, simd);
  EXPECT_EQ(fits_scalar, fits_simd) << "tile " << tile;
  if (!fits_scalar || !fits_simd) return 0;
  EXPECT_EQ(scalar.count, simd.count) << "tile " << tile;
  if (scalar.count != simd.count) return 0;
  const size_t n = scalar.count;
  const auto same = [&](const void* a, const void* b, size_t bytes, const char* what) {
    if (n && std::memcmp(a, b, bytes) != 0) {
      ADD_FAILURE() << "tile " << tile << ": " << what << " differs";
      return false;
    }
    return true;
  };
  bool ok = same(scalar.texel, simd.texel, n * sizeof(uint16_t), "texel") &&
            same(scalar.depth, simd.depth, n * sizeof(float), "depth") && same(scalar.b, simd.b, n * sizeof(float), "b");
  if (scalar.wide())
    ok = ok && same(scalar.a, simd.a, n * sizeof(float), "a") && same(scalar.t, simd.t, n * sizeof(float), "t") &&
         same(scalar.segment, simd.segment, n * sizeof(uint32_t), "segment");
  return ok ? n : 0;
}

// Every tile of the raster, both storage forms: the reference once per tile against every Highway
// target this CPU runs. Returns the fragments of one pass.
uint64_t expect_same_raster(const SegmentRaster& raster, size_t capacity, const std::string& what) {
  const std::vector<int64_t> targets = hs::cpu::simd_raster_targets();
  EXPECT_FALSE(targets.empty());
  uint64_t fragments = 0;
  for (bool wide : {false, true}) {
    SCOPED_TRACE(wide ? "wide" : "narrow");
    TileFragments scalar, simd;
    scalar.reserve(capacity, wide);
    simd.reserve(capacity, wide);
    std::vector<uint64_t> total(targets.size());
    for (uint32_t tile = 0; tile < raster.tile_count() && !::testing::Test::HasFailure(); ++tile) {
      const bool fits = hs::cpu::rasterize_tile_into_scalar(raster, tile, scalar);
      for (size_t k = 0; k < targets.size(); ++k) {
        hs::cpu::force_simd_raster_target(targets[k]);
        SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(targets[k]));
        EXPECT_STREQ(hs::cpu::simd_raster_target_name(), hs::cpu::simd_target_name(targets[k]));
        total[k] += expect_same_tile(raster, tile, scalar, fits, simd);
      }
    }
    hs::cpu::force_simd_raster_target(0);
    if (::testing::Test::HasFailure()) return 0;
    std::string names;
    for (size_t k = 0; k < targets.size(); ++k) {
      names += std::string(" ") + hs::cpu::simd_target_name(targets[k]);
      EXPECT_EQ(total[k], total[0]);
    }
    std::printf("[ simd     ] %s, %s: %llu fragments identical on%s\n", what.c_str(), wide ? "wide" : "narrow",
                (unsigned long long)total[0], names.c_str());
    fragments = total[0];
  }
  return fragments;
}

// Random segments of every shape on a raster that is not a whole number of tiles.
struct RandomScene {
  std::vector<ProjectedPoint> points;
  std::vector<uint32_t> first;
  int width = 100, height = 70;
};

RandomScene random_scene(uint64_t seed, bool perspective) {
  hs_test::Rng rng(seed);
  RandomScene sc;
  const auto add = [&](float x0, float y0, float x1, float y1, float w0, float w1) {
    ProjectedPoint p0{}, p1{};
    p0.x = x0, p0.y = y0, p1.x = x1, p1.y = y1;
    p0.width = w0, p1.width = w1;
    p0.depth = float(rng.uniform()), p1.depth = float(rng.uniform());
    // Opacities from the faint (fragments under kMinFragmentOpacity) to nearly opaque (the
    // logarithm's branch and its clamp).
    const double o = rng.uniform();
    p0.opacity = o < 0.1 ? 1e-5f : (o < 0.3 ? 1.0f : float(rng.uniform()));
    p1.opacity = o < 0.1 ? 2e-5f : float(rng.uniform(0.5 * p0.opacity, 1.0));
    p0.inv_z = p1.inv_z = 1.0f;
    if (perspective && rng.uniform() < 0.8) p0.inv_z = float(rng.uniform(0.2, 3.0)), p1.inv_z = float(rng.uniform(0.2, 3.0));
    sc.first.push_back(uint32_t(sc.points.size()));
    sc.points.push_back(p0);
    sc.points.push_back(p1);
  };
  const auto coord = [&](double range) { return float(rng.uniform(-8.0, range + 8.0)); };
  for (int i = 0; i < 2000; ++i) {
    const float x = coord(sc.width), y = coord(sc.height);
    const float w = float(rng.uniform(0.05, 1.5)), w1 = float(rng.uniform(0.05, 1.5));
    switch (i % 10) {
      case 0:  // tiny
        add(x, y, x + float(rng.uniform(-1e-3, 1e-3)), y + float(rng.uniform(-1e-3, 1e-3)), w, w1);
        break;
      case 1:  // seen end-on: no length, or just above the 1e-12 threshold on len^2
        add(x, y, x, y, w, w1);
        add(x, y, x + 2e-6f, y, w, w1);
        break;
      case 2: {  // long diagonal across many tiles
        const float a = float(rng.uniform(0.0, 6.283185307179586)), len = float(rng.uniform(20.0, 120.0));
        add(x, y, x + len * std::cos(a), y + len * std::sin(a), w, w1);
        break;
      }
      case 3:  // wide
        add(x, y, x + float(rng.uniform(-6.0, 6.0)), y + float(rng.uniform(-6.0, 6.0)), float(rng.uniform(2.0, 20.0)),
            float(rng.uniform(0.0, 20.0)));
        break;
      case 4: {  // ends on tile edges and texel centres
        const float ex = 16.0f * float(int(rng.uniform(0.0, 7.0))) + float(int(rng.uniform(-1.0, 2.0))) * 0.5f;
        const float ey = 16.0f * float(int(rng.uniform(0.0, 5.0))) + float(int(rng.uniform(-1.0, 2.0))) * 0.5f;
        add(ex, ey, ex + float(rng.uniform(-10.0, 10.0)), ey + float(rng.uniform(-10.0, 10.0)), w, w1);
        break;
      }
      case 5:  // exactly horizontal or vertical: row_span's slab branches
        if (rng.uniform() < 0.5)
          add(x, y, x + float(rng.uniform(-15.0, 15.0)), y, w, w1);
        else
          add(x, y, x, y + float(rng.uniform(-15.0, 15.0)), w, w1);
        break;
      case 6:  // nearly axis-aligned: directions around the 1e-6 threshold
        add(x, y, x + 10.0f, y + float(rng.uniform(-1e-4, 1e-4)), w, w1);
        break;
      default:  // short, any direction
        add(x, y, x + float(rng.uniform(-5.0, 5.0)), y + float(rng.uniform(-5.0, 5.0)), w, w1);
        break;
    }
  }
  // A strand: consecutive segments sharing points.
  const uint32_t base = uint32_t(sc.points.size());
  for (int k = 0; k < 40; ++k) {
    ProjectedPoint p{};
    p.x = 10.0f + 2.0f * float(k), p.y = 35.0f + 10.0f * std::sin(0.3f * float(k));
    p.width = 0.4f, p.opacity = 0.7f, p.depth = 0.5f + 0.01f * float(k), p.inv_z = perspective ? 1.0f + 0.02f * float(k) : 1.0f;
    sc.points.push_back(p);
    if (k) sc.first.push_back(base + uint32_t(k) - 1);
  }
  return sc;
}

TEST(TileRasterSimd, RandomSegmentsMatchScalar) {
  for (bool perspective : {false, true})
    for (float kernel_width : {0.4f, 1.0f, 2.5f}) {
      SCOPED_TRACE(std::string(perspective ? "perspective" : "orthographic") + ", kernel width " +
                   std::to_string(kernel_width));
      RandomScene sc = random_scene(perspective ? 7 : 3, perspective);
      const SegmentRaster raster(sc.points, sc.first, sc.width, sc.height, kernel_width, kMemory);
      EXPECT_GT(expect_same_raster(raster, 1 << 17, "random"), 10000u);
      if (HasFailure()) return;
    }
}

// Bands of a tile (how a tile too dense for the buffer is handed over): the same fragments as the
// scalar band, for horizontal and vertical bands and odd rectangles, with and without a mesh.
TEST(TileRasterSimd, BandsMatchScalar) {
  for (bool perspective : {false, true}) {
    RandomScene sc = random_scene(perspective ? 13 : 17, perspective);
    SegmentRaster raster(sc.points, sc.first, sc.width, sc.height, 1.0f, kMemory);
    hs_test::Rng rng(9);
    std::vector<float> opaque(size_t(sc.width) * size_t(sc.height));
    for (float& d : opaque) d = rng.uniform() < 0.3 ? 2.0f : float(rng.uniform());
    for (bool mesh : {false, true}) {
      raster.set_opaque_depth(mesh ? &opaque : nullptr);
      for (bool wide : {false, true}) {
        TileFragments scalar, simd;
        scalar.reserve(1 << 17, wide);
        simd.reserve(1 << 17, wide);
        uint64_t total = 0;
        for (int64_t target : hs::cpu::simd_raster_targets()) {
          hs::cpu::force_simd_raster_target(target);
          SCOPED_TRACE(std::string(perspective ? "perspective" : "orthographic") + (mesh ? ", mesh" : "") +
                       (wide ? ", wide" : ", narrow") + ", target " + hs::cpu::simd_target_name(target));
          for (uint32_t tile = 0; tile < raster.tile_count() && !HasFailure(); ++tile) {
            const int tx0 = int(tile % uint32_t(raster.tiles_x())) * 16, ty0 = int(tile / uint32_t(raster.tiles_x())) * 16;
            const int tx1 = std::min(tx0 + 16, sc.width), ty1 = std::min(ty0 + 16, sc.height);
            const int bands[][4] = {{tx0, ty0, tx1, std::min(ty0 + 4, ty1)},     {tx0, ty0 + 4, tx1, ty1},
                                    {tx0, ty0, std::min(tx0 + 7, tx1), ty1},     {tx0 + 7, ty0, tx1, ty1},
                                    {tx0 + 3, ty0 + 5, std::min(tx0 + 6, tx1), std::min(ty0 + 10, ty1)}};
            for (const auto& b : bands) {
              if (b[0] >= b[2] || b[1] >= b[3]) continue;
              SCOPED_TRACE("tile " + std::to_string(tile) + " band " + std::to_string(b[0]) + "," + std::to_string(b[1]) +
                           " to " + std::to_string(b[2]) + "," + std::to_string(b[3]));
              ASSERT_TRUE(hs::cpu::rasterize_band_into_scalar(raster, tile, b[0], b[1], b[2], b[3], scalar));
              ASSERT_TRUE(hs::cpu::rasterize_band_into_simd(raster, tile, b[0], b[1], b[2], b[3], simd));
              ASSERT_EQ(scalar.count, simd.count);
              const size_t n = scalar.count;
              total += n;
              ASSERT_EQ(std::memcmp(scalar.texel, simd.texel, n * sizeof(uint16_t)), 0);
              ASSERT_EQ(std::memcmp(scalar.depth, simd.depth, n * sizeof(float)), 0);
              ASSERT_EQ(std::memcmp(scalar.b, simd.b, n * sizeof(float)), 0);
              if (wide) {
                ASSERT_EQ(std::memcmp(scalar.a, simd.a, n * sizeof(float)), 0);
                ASSERT_EQ(std::memcmp(scalar.t, simd.t, n * sizeof(float)), 0);
                ASSERT_EQ(std::memcmp(scalar.segment, simd.segment, n * sizeof(uint32_t)), 0);
              }
            }
          }
        }
        hs::cpu::force_simd_raster_target(0);
        EXPECT_GT(total, 10000u);
      }
    }
  }
}

// Meshes hide hair: fragments behind the opaque depth are dropped the same way.
TEST(TileRasterSimd, OpaqueDepthMatchesScalar) {
  for (bool perspective : {false, true}) {
    RandomScene sc = random_scene(11, perspective);
    SegmentRaster raster(sc.points, sc.first, sc.width, sc.height, 1.0f, kMemory);
    hs_test::Rng rng(5);
    std::vector<float> opaque(size_t(sc.width) * size_t(sc.height));
    for (float& d : opaque) d = rng.uniform() < 0.2 ? 2.0f : float(rng.uniform());
    raster.set_opaque_depth(&opaque);
    TileFragments all;
    all.reserve(1 << 17, false);
    uint64_t kept = 0, total = 0;
    for (uint32_t t = 0; t < raster.tile_count(); ++t) {
      ASSERT_TRUE(hs::cpu::rasterize_tile_into_scalar(raster, t, all));
      kept += all.count;
    }
    raster.set_opaque_depth(nullptr);
    for (uint32_t t = 0; t < raster.tile_count(); ++t) {
      ASSERT_TRUE(hs::cpu::rasterize_tile_into_scalar(raster, t, all));
      total += all.count;
    }
    ASSERT_LT(kept, total * 9 / 10) << "the mesh hides too little to test anything";
    ASSERT_GT(kept, total / 10);
    raster.set_opaque_depth(&opaque);
    expect_same_raster(raster, 1 << 17, perspective ? "opaque depth, perspective" : "opaque depth");
  }
}

// The SIMD form skips a CDF lookup's gathers where every kept lane lies off the table (u <= 0 or
// u >= kCdfTableSize - 1: exactly 0 or 1). Horizontal strands, each alone in a 16-texel band, put
// a whole row of lanes at one CDF argument, exactly on the table's ends and 1 and 2 steps inside:
// kernel width 0.5 (4 sigma = 2 texels, a step 1/256 texel), texel centres 0.5 texel off the axis,
// so (half_width - 0.5) / sigma = 4 - k / 128 for width 5 - k / 128 (u = 1024 - k), and
// (-half_width - 0.5) / sigma = -4 + k / 128 for width 3 - k / 128 (u = k). Every value is exact in
// float.
TEST(TileRasterSimd, CdfTableEndsMatchScalar) {
  std::vector<ProjectedPoint> points;
  std::vector<uint32_t> first;
  int band = 0;
  for (float width0 : {5.0f, 3.0f})
    for (int k = 0; k < 3; ++k, ++band) {
      ProjectedPoint p0{}, p1{};
      p0.x = 1.0f, p1.x = 15.0f;
      p0.y = p1.y = 16.0f * float(band) + 8.0f;
      p0.width = p1.width = width0 - float(k) / 128.0f;
      p0.opacity = p1.opacity = 0.5f;
      p0.depth = 0.25f, p1.depth = 0.75f;
      p0.inv_z = p1.inv_z = 1.0f;
      first.push_back(uint32_t(points.size()));
      points.push_back(p0);
      points.push_back(p1);
    }
  const SegmentRaster raster(points, first, 16, 16 * band, 0.5f, kMemory);
  EXPECT_GT(expect_same_raster(raster, 1 << 12, "CDF table ends"), 6u * 16u * 4u);
}

// A tile with more fragments than the buffer holds: both say so; with exactly enough, both fit.
// Capacities near the count exercise the SIMD form's last-lanes path.
TEST(TileRasterSimd, OverflowMatchesScalar) {
  RandomScene sc = random_scene(3, false);
  const SegmentRaster raster(sc.points, sc.first, sc.width, sc.height, 1.0f, kMemory);
  for (int64_t target : hs::cpu::simd_raster_targets()) {
    hs::cpu::force_simd_raster_target(target);
    SCOPED_TRACE(std::string("target ") + hs::cpu::simd_target_name(target));
    for (bool wide : {false, true}) {
      TileFragments big;
      big.reserve(1 << 17, wide);
      int tested = 0;
      for (uint32_t tile = 0; tile < raster.tile_count() && !HasFailure(); ++tile) {
        ASSERT_TRUE(hs::cpu::rasterize_tile_into_scalar(raster, tile, big));
        const size_t n = big.count;
        if (n < 40) continue;
        ++tested;
        for (size_t capacity : {size_t(1), n / 2, n - 17, n - 1, n, n + 1, n + 5, n + 16}) {
          SCOPED_TRACE("tile " + std::to_string(tile) + " of " + std::to_string(n) + " fragments, capacity " +
                       std::to_string(capacity));
          TileFragments scalar, simd;
          scalar.reserve(capacity, wide);
          simd.reserve(capacity, wide);
          const bool fits = hs::cpu::rasterize_tile_into_scalar(raster, tile, scalar);
          EXPECT_EQ(fits, capacity >= n);
          expect_same_tile(raster, tile, scalar, fits, simd);
        }
      }
      EXPECT_GT(tested, 5);
    }
  }
  hs::cpu::force_simd_raster_target(0);
}

// rasterize_tile_into runs the SIMD form unless told otherwise; both give the reference result.
TEST(TileRasterSimd, DispatchAndScalarSwitch) {
  RandomScene sc = random_scene(3, false);
  const SegmentRaster raster(sc.points, sc.first, sc.width, sc.height, 1.0f, kMemory);
  TileFragments ref, got;
  ref.reserve(1 << 17, true);
  got.reserve(1 << 17, true);
  const bool was_scalar = hs::cpu::scalar_raster();
  for (bool scalar : {false, true}) {
    hs::cpu::set_scalar_raster(scalar);
    EXPECT_EQ(hs::cpu::scalar_raster(), scalar);
    for (uint32_t tile = 0; tile < raster.tile_count(); ++tile) {
      ASSERT_TRUE(hs::cpu::rasterize_tile_into_scalar(raster, tile, ref));
      ASSERT_TRUE(hs::cpu::rasterize_tile_into(raster, tile, got));
      ASSERT_EQ(ref.count, got.count);
      ASSERT_EQ(std::memcmp(ref.depth, got.depth, ref.count * sizeof(float)), 0);
    }
  }
  hs::cpu::set_scalar_raster(was_scalar);
  std::printf("[ simd     ] rasterize_tile_into runs %s\n", hs::cpu::simd_raster_target_name());
}

std::filesystem::path sintel_path() {
  const char* override_dir = std::getenv("HS_SHARED_DATA");
  const std::filesystem::path dir = override_dir && *override_dir ? override_dir : HS_SHARED_DATA_DIR;
  return dir / "sintel" / "sintel_hair.tfx";
}

// The real groom at 1024^2, every tile, under a sun and under a point light (perspective depth).
TEST(TileRasterSimd, SintelMatchesScalar) {
  const std::filesystem::path path = sintel_path();
  if (!std::filesystem::exists(path))
    GTEST_SKIP() << "Sintel data not found at " << path << " (set HS_SHARED_DATA to the shared data folder)";
  hs::io::HairLoadOptions options;
  options.up = hs::io::UpAxis::Y;
  options.default_radius = 1e-4f;  // as `hairshadow bench` loads it (its --radius, --opacity)
  options.default_opacity = 0.5f;
  const hs::Strands hair = hs::io::load_tfx(path.string(), options);
  hs::Settings st;
  st.shadow_resolution = 1024;
  glm::vec3 lo = hair.points[0], hi = hair.points[0];
  for (const glm::vec3& p : hair.points) lo = glm::min(lo, p), hi = glm::max(hi, p);
  const glm::vec3 centre = 0.5f * (lo + hi);
  const hs::Light lights[] = {hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.3f, -1.0f))),
                              hs_test::point_light(centre + 1.5f * (hi - lo) * glm::vec3(-0.6f, -0.7f, 1.0f))};
  for (const hs::Light& light : lights) {
    SCOPED_TRACE(light.type == hs::LightType::Sun ? "sun" : "point light");
    const hs::LightView view = hs::LightView::fit(light, hair.points, st.shadow_resolution);
    const SegmentRaster raster({&hair}, view, st, kMemory);
    EXPECT_GT(expect_same_raster(raster, 1 << 20, light.type == hs::LightType::Sun ? "Sintel 1024^2, sun"
                                                                                  : "Sintel 1024^2, point light"),
              5000000u);
    if (HasFailure()) return;
  }
}

}  // namespace
