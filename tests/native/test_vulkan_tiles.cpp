// The Vulkan backend's tile programs (shaders/dc_tiles.comp): dc and dc-fused in one dispatch per
// 8x8 block, with the block's fragments in shared memory, against the same build as a dispatch
// per pass (VulkanBackend::set_tile_programs({false})). Both run the same per-texel arithmetic
// over the same fragments in the same order, so the maps must be equal to the bit: no tolerance.
// The fallback (a block whose fragments do not fit re-walks the segments per pass) is forced by a
// lower fragment budget, and reached for real by a dense scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "core/error.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

#if HS_HAVE_VULKAN
#include "vulkan/gpu_passes.h"
#include "vulkan/vulkan_backend.h"
#include "vulkan/vulkan_device.h"

namespace {

using hs::Method;
using hs::VisibilityMap;
using hs::vk::VulkanBackend;

VulkanBackend* backend_or_null() {
  static std::unique_ptr<VulkanBackend> backend;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      backend = VulkanBackend::create(hs::vk::DeviceChoice::Any);
    } catch (const hs::Error&) {
    }
  }
  return backend.get();
}

#define SKIP_WITHOUT_TILE_PROGRAMS()                                                          \
  VulkanBackend* vulkan = backend_or_null();                                                  \
  if (!vulkan) GTEST_SKIP() << "no Vulkan device; install mesa-vulkan-drivers";               \
  if (!vulkan->tile_program(Method::Dc)) GTEST_SKIP() << "this device has no room for a tile program"

// Restores the default (tile programs on, the shader's own budget) however a test ends.
struct TileProgramsAs {
  VulkanBackend& backend;
  TileProgramsAs(VulkanBackend& b, VulkanBackend::TilePrograms t) : backend(b) { backend.set_tile_programs(t); }
  ~TileProgramsAs() { backend.set_tile_programs({}); }
};

VisibilityMap build_with(VulkanBackend& vulkan, const hs::BuildRequest& req, VulkanBackend::TilePrograms t) {
  TileProgramsAs scope(vulkan, t);
  return vulkan.build_visibility(req);
}

hs::BuildRequest request(const std::vector<const hs::Strands*>& hair, const hs::Light& light, const hs::Settings& st,
                         Method method) {
  hs::BuildRequest req;
  req.hair = hair;
  req.light = light;
  req.settings = st;
  req.method = method;
  return req;
}

uint64_t blocks_of(int resolution) {
  const uint64_t tiles = uint64_t((resolution + HS_TILE_SIZE - 1) / HS_TILE_SIZE);
  const uint64_t per_tile = HS_TILE_SIZE / HS_BLOCK_SIDE;
  return tiles * tiles * per_tile * per_tile;
}

// The tile program's map against the pass-per-dispatch one: every texel to the bit, the same pass
// names in the stats, the same fragment count.
void expect_same_map(const char* what, const VisibilityMap& tiles, const VisibilityMap& passes) {
  SCOPED_TRACE(what);
  ASSERT_EQ(tiles.texels.size(), passes.texels.size());
  ASSERT_FALSE(tiles.texels.empty());
  size_t differing = 0;
  for (size_t i = 0; i < tiles.texels.size(); ++i)
    differing += std::memcmp(&tiles.texels[i], &passes.texels[i], sizeof(float)) != 0;
  EXPECT_EQ(differing, 0u) << "of " << tiles.texels.size() << " floats";
  std::vector<std::string> names_tiles, names_passes;
  for (const hs::PassTiming& t : tiles.stats.passes) names_tiles.push_back(t.name);
  for (const hs::PassTiming& t : passes.stats.passes) names_passes.push_back(t.name);
  EXPECT_EQ(names_tiles, names_passes);
  EXPECT_EQ(tiles.stats.geometry_passes, passes.stats.geometry_passes);
  EXPECT_EQ(tiles.stats.fragments, passes.stats.fragments);
  EXPECT_GT(tiles.stats.fragments, 0u);
  EXPECT_EQ(passes.stats.rasterizations, passes.stats.geometry_passes);  // a walk per geometry pass
  EXPECT_EQ(passes.stats.fallback_tiles, 0u);
  std::printf("[ tiles   ] %-30s %llu fragments, %llu blocks fell back, %d walks (per pass: %d)\n", what,
              (unsigned long long)tiles.stats.fragments, (unsigned long long)tiles.stats.fallback_tiles,
              tiles.stats.rasterizations, passes.stats.rasterizations);
}

TEST(VulkanTilePrograms, FitTheDevicesSharedMemory) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  for (Method m : {Method::Dc, Method::DcFused}) {
    const VulkanBackend::TileProgram t = *vulkan->tile_program(m);
    EXPECT_LE(t.shared_bytes, vulkan->device().info().limits.maxComputeSharedMemorySize);
    EXPECT_GT(t.block_fragments, 0u);
    std::printf("[ tiles   ] %s: %s, %u fragments per 8x8 block, %u bytes of shared memory (the device: %u)\n",
                hs::method_name(m), t.pipeline, t.block_fragments, t.shared_bytes,
                vulkan->device().info().limits.maxComputeSharedMemorySize);
  }
  EXPECT_FALSE(vulkan->tile_program(Method::Depth));  // one walk already: nothing to fuse
  // The loop budget: two unrolled walks, then three rolled ones where a block falls back or
  // three sweeps of a full list.
  EXPECT_EQ(hs::vk::tile_program_back_edges(0, 100), 2 * 2 + 300 + 64 + 16u);
  EXPECT_EQ(hs::vk::tile_program_back_edges(6400, 100), 2 * (800 + 2 * 101) + 3 * (6400 + 2 * 101) + 64 + 16u);
}

// Sun and point light (partial edge tiles: 100 is no multiple of 16, so some blocks lie wholly
// off the raster), with and without a mesh in the cloud, K = 4 and 8. The cloud is dense (up to
// about 5000 fragments in an 8x8 block at 64^2): some blocks fall back, none at 128^2.
TEST(VulkanTilePrograms, SameMapsAsADispatchPerPass) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  hs::Mesh ground;
  ground.positions = {{-3, -3, 0.1f}, {3, -3, 0.1f}, {3, 3, 0.1f}, {-3, 3, 0.1f}};
  ground.indices = {0, 1, 2, 0, 2, 3};
  for (Method m : {Method::Dc, Method::DcFused}) {
    hs::BuildRequest sun = request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))),
                                   hs_test::settings(64, 0.75f), m);
    hs::Settings st = hs_test::settings(100, 1.0f);
    st.clusters = 8;
    st.init_scale = 0.25f;
    hs::BuildRequest point = request({&cloud}, hs_test::point_light(glm::vec3(0.5f, -0.4f, 4.0f)), st, m);
    hs::BuildRequest mesh = sun;
    mesh.meshes = {&ground};
    hs::BuildRequest fine = sun;
    fine.settings.shadow_resolution = 128;
    for (const auto& [name, req] : {std::pair{"sun 64", sun}, std::pair{"point 100 K8", point},
                                    std::pair{"sun 64 + mesh", mesh}, std::pair{"sun 128", fine}}) {
      const VisibilityMap tiles = build_with(*vulkan, req, {});
      const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
      expect_same_map((std::string(hs::method_name(m)) + " " + name).c_str(), tiles, passes);
      EXPECT_EQ(tiles.stats.rasterizations, tiles.stats.fallback_tiles ? tiles.stats.geometry_passes : 2);
      if (req.settings.shadow_resolution == 128) {
        EXPECT_EQ(tiles.stats.fallback_tiles, 0u);
      }
    }
  }
}

// A lower budget makes blocks fall back: every block (budget 1), or some of them (the mean
// block's fragments, or the shader's capacity if lower, halved); the maps stay those of a dispatch per
// pass.
TEST(VulkanTilePrograms, BlocksThatFallBackGiveTheSameMaps) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  const int res = 48;
  for (Method m : {Method::Dc, Method::DcFused}) {
    const hs::BuildRequest req =
        request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))), hs_test::settings(res), m);
    const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
    // Blocks with at least one fragment all fall back under a budget of 1 fragment.
    const VisibilityMap all = build_with(*vulkan, req, {true, 1});
    expect_same_map((std::string(hs::method_name(m)) + " budget 1").c_str(), all, passes);
    EXPECT_GT(all.stats.fallback_tiles, blocks_of(res) / 2);
    EXPECT_LE(all.stats.fallback_tiles, blocks_of(res));
    EXPECT_EQ(all.stats.rasterizations, all.stats.geometry_passes);
    const uint32_t budget =
        std::min(uint32_t(passes.stats.fragments / blocks_of(res)), vulkan->tile_program(m)->block_fragments) / 2;
    const VisibilityMap some = build_with(*vulkan, req, {true, budget});
    expect_same_map((std::string(hs::method_name(m)) + " budget " + std::to_string(budget)).c_str(), some, passes);
    EXPECT_GT(some.stats.fallback_tiles, 0u);
    EXPECT_LT(some.stats.fallback_tiles, all.stats.fallback_tiles);
  }
}

// A dense scene overflows the shader's own capacity: 200 strands packed into a small ball, seen
// at 32^2 with a wide kernel, hold more fragments per 8x8 block than shared memory does.
TEST(VulkanTilePrograms, ADenseSceneFallsBackWithTheSameMap) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands dense = hs_test::make_cloud(200, 12, 17, 0.004f, 0.3f, 0.03f);
  const hs::BuildRequest req =
      request({&dense}, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), hs_test::settings(32, 2.0f), Method::Dc);
  const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
  const VisibilityMap tiles = build_with(*vulkan, req, {});
  expect_same_map("dense dc 32", tiles, passes);
  EXPECT_GT(tiles.stats.fallback_tiles, 0u)
      << tiles.stats.fragments << " fragments over " << blocks_of(32) << " blocks of "
      << vulkan->tile_program(Method::Dc)->block_fragments;
  EXPECT_EQ(tiles.stats.rasterizations, 4);
}

}  // namespace

#endif  // HS_HAVE_VULKAN
