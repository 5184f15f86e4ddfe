// The Vulkan backend's tile programs (shaders/dc_tiles.comp, shaders/dcplus_tiles.comp): dc,
// dc-fused and dc-plus (over its choices) in one dispatch per 8x8 block, with the block's fragments in shared memory, against the same build as a dispatch
// per pass (VulkanBackend::set_tile_programs({false})). Both run the same per-texel arithmetic
// over the same fragments in the same order, so the maps must be equal to the bit: no tolerance.
// A block whose fragments do not fit shared memory keeps them in the spill buffer, or, where that
// has no room left, re-walks the segments per pass: both are forced by a lower fragment budget
// per block (and a cap on the spill buffer, or a lower memory_limit_mb), and reached for real by
// a dense scene.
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
#include "shadow/method_plan.h"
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

using hs_test::request;

// The 8x8 blocks that own a texel of a resolution^2 raster (those of a partial tile wholly past its
// edge own none, and the stats leave them out).
uint64_t blocks_of(int resolution) {
  const uint64_t per_side = uint64_t((resolution + HS_BLOCK_SIDE - 1) / HS_BLOCK_SIDE);
  return per_side * per_side;
}

constexpr uint64_t kFragmentBytes = hs::vk::kSpillFragmentBytes;

// What the block stats must say of any tile program's build: every block on the raster counted
// once, where it kept its lists; the spill buffer's bytes those of the spilled blocks, within
// its capacity, and everything that did not fit shared memory asked for when none re-walked.
void expect_blocks_add_up(const VisibilityMap& tiles) {
  const hs::BlockStats& b = tiles.stats.block_stats;
  EXPECT_EQ(b.shared_blocks + b.spilled_blocks + b.rewalked_blocks, blocks_of(tiles.resolution));
  EXPECT_EQ(tiles.stats.fallback_tiles, b.rewalked_blocks);
  EXPECT_LE(b.spill_bytes, b.spill_capacity_bytes);
  EXPECT_LE(b.spill_bytes, b.spill_wanted_bytes);
  EXPECT_LE(b.spill_wanted_bytes, tiles.stats.fragments * kFragmentBytes);
  EXPECT_EQ(b.spilled_blocks == 0, b.spill_bytes == 0);
  if (b.rewalked_blocks == 0) {
    EXPECT_EQ(b.spill_bytes, b.spill_wanted_bytes);
  }
  EXPECT_LE(b.peak_fragments, tiles.stats.fragments);
  EXPECT_GE(tiles.stats.peak_bytes, b.spill_capacity_bytes);  // the spill buffer counts, held or not
  EXPECT_EQ(tiles.stats.rasterizations, b.rewalked_blocks ? tiles.stats.geometry_passes : 2);
  std::printf("[ tiles   ] blocks: %llu in shared memory, %llu spilled (%llu of %llu bytes; %llu asked), %llu "
              "re-walked; the fullest %llu fragments\n",
              (unsigned long long)b.shared_blocks, (unsigned long long)b.spilled_blocks,
              (unsigned long long)b.spill_bytes, (unsigned long long)b.spill_capacity_bytes,
              (unsigned long long)b.spill_wanted_bytes, (unsigned long long)b.rewalked_blocks,
              (unsigned long long)b.peak_fragments);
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
  EXPECT_EQ(passes.stats.block_stats.shared_blocks + passes.stats.block_stats.spilled_blocks, 0u);
  expect_blocks_add_up(tiles);
  std::printf("[ tiles   ] %-30s %llu fragments, %llu blocks fell back, %d walks (per pass: %d)\n", what,
              (unsigned long long)tiles.stats.fragments, (unsigned long long)tiles.stats.fallback_tiles,
              tiles.stats.rasterizations, passes.stats.rasterizations);
}

TEST(VulkanTilePrograms, FitTheDevicesSharedMemory) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  for (Method m : {Method::Dc, Method::DcFused, Method::DcPlus}) {
    const VulkanBackend::TileProgram t = *vulkan->tile_program(m);
    // dc-plus's own loops: the quantile histogram's 64 slices zeroed and walked, K quantiles.
    EXPECT_EQ(t.own_loops, m == Method::DcPlus ? 2 * 64 + HS_MAX_K + 16u : 0u);
    EXPECT_LE(t.shared_bytes, vulkan->device().info().limits.maxComputeSharedMemorySize);
    EXPECT_GT(t.block_fragments, 0u);
    std::printf("[ tiles   ] %s: %s, %u fragments per 8x8 block, %u bytes of shared memory (the device: %u)\n",
                hs::method_name(m), t.pipeline, t.block_fragments, t.shared_bytes,
                vulkan->device().info().limits.maxComputeSharedMemorySize);
  }
  EXPECT_FALSE(vulkan->tile_program(Method::Depth));  // one walk already: nothing to fuse
  // The loop budget: two unrolled walks, then three rolled ones where a block falls back or
  // three sweeps of a full list (a spilled texel's list: at most a fragment per segment), the
  // prefix sum of 64 counts and the spill cursor's tries.
  EXPECT_EQ(hs::vk::tile_program_back_edges(0, 100), 2 * 2 + 300 + 64 + HS_SPILL_TRIES + 16u);
  EXPECT_EQ(hs::vk::tile_program_back_edges(6400, 100),
            2 * (800 + 2 * 101) + 3 * (6400 + 2 * 101) + 64 + HS_SPILL_TRIES + 16u);
  // dc-plus with three Lloyd steps and the ramp's histogram: four sweeps, and its own loops.
  EXPECT_EQ(hs::vk::tile_program_back_edges(6400, 100, 4, 160),
            2 * (800 + 2 * 101) + 4 * (6400 + 2 * 101) + 64 + HS_SPILL_TRIES + 160 + 16u);
  EXPECT_EQ(hs::vk::tile_program_back_edges(0, 7000, 4, 160), 2 * 2 + 4 * 7000 + 64 + HS_SPILL_TRIES + 160 + 16u);
}

// The sweeps the loop bound counts: each plan's geometry passes after the first, at least 3.
// Over the plans themselves (method_plan), so a plan that gains a pass moves the bound with it.
TEST(VulkanTilePrograms, LoopBoundCountsEverySweepOfAPlan) {
  const auto sweeps = [](Method m, const hs::Settings& st) {
    return hs::vk::tile_program_sweeps(hs::method_plan(m, st));
  };
  hs::Settings st;
  EXPECT_EQ(sweeps(Method::Dc, st), 3u);       // means, spread, histogram
  EXPECT_EQ(sweeps(Method::DcFused, st), 3u);  // two sweeps, dc's bound
  st.dcplus_reconstruction = 0;                // the ramp: a histogram sweep after the Lloyd steps
  for (int lloyd = 1; lloyd <= 3; ++lloyd) {
    st.dcplus_lloyd_steps = lloyd;
    EXPECT_EQ(sweeps(Method::DcPlus, st), uint64_t(std::max(lloyd + 1, 3))) << lloyd << " Lloyd steps";
  }
  st.dcplus_reconstruction = 1;
  st.dcplus_lloyd_steps = 3;
  EXPECT_EQ(sweeps(Method::DcPlus, st), 3u);
}

// Sun and point light (partial edge tiles: 100 is no multiple of 16, so some blocks lie wholly
// off the raster), with and without a mesh in the cloud, K = 4 and 8. The cloud is dense (up to
// about 5000 fragments in an 8x8 block at 64^2): some blocks spill, none at 128^2, and the spill
// buffer has room for all of them.
TEST(VulkanTilePrograms, SameMapsAsADispatchPerPass) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  hs::Mesh ground;
  ground.positions = {{-3, -3, 0.1f}, {3, -3, 0.1f}, {3, 3, 0.1f}, {-3, 3, 0.1f}};
  ground.indices = {0, 1, 2, 0, 2, 3};
  for (Method m : {Method::Dc, Method::DcFused, Method::DcPlus}) {
    hs::BuildRequest sun = request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))),
                                   hs_test::settings(64, 0.75f), m);
    hs::Settings st = hs_test::settings(100, 1.0f);
    st.clusters = 8;
    st.init_scale = 0.25f;
    st.dcplus_clusters = 5, st.dcplus_lloyd_steps = 3;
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
      EXPECT_EQ(tiles.stats.block_stats.rewalked_blocks, 0u);
      EXPECT_EQ(tiles.stats.rasterizations, 2);
      if (req.settings.shadow_resolution == 128) {
        EXPECT_EQ(tiles.stats.block_stats.spilled_blocks, 0u);
      }
    }
  }
}

// A lower budget makes blocks spill: every block with more than one fragment (budget 1), or
// some of them (the mean block's fragments, or the shader's capacity if lower, halved); with the
// spill buffer off (spill_fragments 0), the same blocks re-walk instead. Every map stays that of
// a dispatch per pass. dc-plus with every kind of walk: quantiles, three Lloyd steps (the bits in
// the last), the ramp's histogram.
TEST(VulkanTilePrograms, BlocksThatSpillOrReWalkGiveTheSameMaps) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  const int res = 48;
  for (Method m : {Method::Dc, Method::DcFused, Method::DcPlus}) {
    const std::string name = hs::method_name(m);
    hs::Settings st = hs_test::settings(res);
    st.dcplus_lloyd_steps = 3, st.dcplus_reconstruction = 0;
    const hs::BuildRequest req = request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))), st, m);
    const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
    const VisibilityMap all = build_with(*vulkan, req, {true, 1});
    expect_same_map((name + " budget 1, spilled").c_str(), all, passes);
    const hs::BlockStats& a = all.stats.block_stats;
    EXPECT_GT(a.spilled_blocks, blocks_of(res) / 2);
    EXPECT_EQ(a.rewalked_blocks, 0u);
    // Every fragment but those of the blocks that kept theirs (one at most each) was spilled.
    EXPECT_LE(a.spill_bytes, passes.stats.fragments * kFragmentBytes);
    EXPECT_GE(a.spill_bytes, (passes.stats.fragments - a.shared_blocks) * kFragmentBytes);
    EXPECT_GT(a.peak_fragments, 1u);
    const VisibilityMap all_rewalked = build_with(*vulkan, req, {true, 1, 0});
    expect_same_map((name + " budget 1, re-walked").c_str(), all_rewalked, passes);
    EXPECT_EQ(all_rewalked.stats.block_stats.rewalked_blocks, a.spilled_blocks);  // the same blocks overflow
    EXPECT_EQ(all_rewalked.stats.block_stats.spilled_blocks, 0u);
    EXPECT_EQ(all_rewalked.stats.block_stats.spill_capacity_bytes, 0u);
    EXPECT_EQ(all_rewalked.stats.block_stats.spill_wanted_bytes, a.spill_wanted_bytes);

    const uint32_t budget =
        std::min(uint32_t(passes.stats.fragments / blocks_of(res)), vulkan->tile_program(m)->block_fragments) / 2;
    const VisibilityMap some = build_with(*vulkan, req, {true, budget});
    expect_same_map((name + " budget " + std::to_string(budget)).c_str(), some, passes);
    EXPECT_GT(some.stats.block_stats.spilled_blocks, 0u);
    EXPECT_LT(some.stats.block_stats.spilled_blocks, a.spilled_blocks);
    EXPECT_GT(some.stats.block_stats.shared_blocks, a.shared_blocks);
    EXPECT_GT(some.stats.block_stats.peak_fragments, budget);
    EXPECT_EQ(some.stats.block_stats.peak_fragments, a.peak_fragments);  // the same fullest block
  }
}

// The spill buffer's bound: capped at half of what the blocks ask for (a test's cap), some blocks
// spill and the others re-walk, with the same map. The bound memory_limit_mb sets, on the buffer
// itself.
TEST(VulkanTilePrograms, BlocksPastTheSpillBoundReWalkWithTheSameMap) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  const int res = 48;
  const hs::BuildRequest req = request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))),
                                       hs_test::settings(res), Method::Dc);
  const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
  const VisibilityMap unbounded = build_with(*vulkan, req, {true, 1});
  const uint64_t wanted = unbounded.stats.block_stats.spill_wanted_bytes;
  ASSERT_GT(unbounded.stats.block_stats.spilled_blocks, 2u);
  ASSERT_EQ(unbounded.stats.block_stats.spill_bytes, wanted);

  const uint64_t cap = wanted / kFragmentBytes / 2;
  const VisibilityMap capped = build_with(*vulkan, req, {true, 1, cap});
  expect_same_map("dc budget 1, spill capped at half", capped, passes);
  const hs::BlockStats& c = capped.stats.block_stats;
  EXPECT_EQ(c.spill_capacity_bytes, cap * kFragmentBytes);
  EXPECT_GT(c.spilled_blocks, 0u);
  EXPECT_GT(c.rewalked_blocks, 0u);
  EXPECT_EQ(c.spilled_blocks + c.rewalked_blocks, unbounded.stats.block_stats.spilled_blocks);
  EXPECT_EQ(c.spill_wanted_bytes, wanted);
  EXPECT_EQ(capped.stats.rasterizations, capped.stats.geometry_passes);

  // The bound from memory_limit_mb (what it leaves beside the build's tile lists and map; at
  // least 16 MiB, more than a scene this test can afford asks for): the buffer never exceeds it,
  // and a bound under one fragment gives none, so that every block that does not fit re-walks.
  for (const uint64_t bound : {uint64_t(1) << 20, uint64_t(3000) * kFragmentBytes + 5}) {
    const hs::vk::Buffer* spill = vulkan->spill_buffer(bound);
    ASSERT_NE(spill, nullptr);
    EXPECT_EQ(spill->size(), bound / kFragmentBytes * kFragmentBytes);
  }
  EXPECT_EQ(vulkan->spill_buffer(kFragmentBytes - 1), nullptr);
  EXPECT_EQ(vulkan->spill_held_bytes(), 0u);
  const hs::vk::Buffer* roomy = vulkan->spill_buffer(uint64_t(1) << 30);
  ASSERT_NE(roomy, nullptr);
  // The builds above wanted little: the least buffer (kInitialSpillBytes only before any build).
  EXPECT_EQ(roomy->size(), VulkanBackend::kMinSpillBytes);
  EXPECT_LE(roomy->size(), uint64_t(1) << 30);
  // The next build takes it as it is, and its peak counts it.
  const VisibilityMap again = build_with(*vulkan, req, {true, 1});
  expect_same_map("dc budget 1, after the bounds", again, passes);
  EXPECT_EQ(again.stats.block_stats.spill_capacity_bytes, roomy->size());
  EXPECT_GE(again.stats.peak_bytes, roomy->size());

  // dc-plus, some blocks spilled and the others re-walked in one build (the ramp: every kind of walk).
  hs::BuildRequest plus = req;
  plus.method = Method::DcPlus;
  plus.settings.dcplus_reconstruction = 0;
  const VisibilityMap plus_passes = build_with(*vulkan, plus, {false, 0});
  const VisibilityMap plus_capped = build_with(*vulkan, plus, {true, 1, cap});
  expect_same_map("dc-plus budget 1, spill capped at half", plus_capped, plus_passes);
  EXPECT_GT(plus_capped.stats.block_stats.spilled_blocks, 0u);
  EXPECT_GT(plus_capped.stats.block_stats.rewalked_blocks, 0u);
  EXPECT_EQ(plus_capped.stats.rasterizations, plus_passes.stats.geometry_passes);
}

// The spill buffer follows the last builds' wants: a large want grows it (an eighth more), it stays
// while any of the last kSpillWindow builds wanted half of it, and then it shrinks back.
TEST(VulkanTilePrograms, TheSpillBufferShrinksWhenRecentBuildsWantLess) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  // Wants within what every device addresses (lavapipe's largest storage buffer is 128 MiB).
  const uint64_t least = VulkanBackend::kMinSpillBytes, bound = uint64_t(1) << 30;
  const uint64_t large = 6 * least, held = large + large / 8;  // 96 MiB wanted: 108 MiB
  // A backend of its own: the shared one's window holds the other tests' builds.
  const std::unique_ptr<VulkanBackend> fresh = VulkanBackend::create(hs::vk::DeviceChoice::Any);
  fresh->note_spill_wanted(large);
  const hs::vk::Buffer* grown = fresh->spill_buffer(bound);
  ASSERT_NE(grown, nullptr);
  EXPECT_EQ(grown->size(), held);
  for (size_t i = 0; i + 1 < VulkanBackend::kSpillWindow; ++i) {
    fresh->note_spill_wanted(0);
    EXPECT_EQ(fresh->spill_buffer(bound)->size(), held) << i;  // the large want is still in the window
  }
  fresh->note_spill_wanted(3 * least);  // the large want leaves the window: 54 MiB wanted
  EXPECT_EQ(fresh->spill_buffer(bound)->size(), held);  // at most twice the want: kept as it is
  for (size_t i = 0; i < VulkanBackend::kSpillWindow; ++i) fresh->note_spill_wanted(0);
  const hs::vk::Buffer* shrunk = fresh->spill_buffer(bound);
  ASSERT_NE(shrunk, nullptr);
  EXPECT_EQ(shrunk->size(), least);
  EXPECT_EQ(fresh->spill_held_bytes(), least);
}

// A dense scene overflows the shader's own capacity: 200 strands packed into a small ball, seen
// at 32^2 with a wide kernel, hold more fragments per 8x8 block than shared memory does. Those
// blocks spill (or, with the spill buffer off, re-walk).
TEST(VulkanTilePrograms, ADenseSceneSpillsWithTheSameMap) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands dense = hs_test::make_cloud(200, 12, 17, 0.004f, 0.3f, 0.03f);
  for (Method m : {Method::Dc, Method::DcPlus}) {
    const std::string name = std::string("dense ") + hs::method_name(m) + " 32";
    const hs::BuildRequest req =
        request({&dense}, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), hs_test::settings(32, 2.0f), m);
    const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
    const VisibilityMap tiles = build_with(*vulkan, req, {});
    expect_same_map(name.c_str(), tiles, passes);
    const uint32_t capacity = vulkan->tile_program(m)->block_fragments;
    EXPECT_GT(tiles.stats.block_stats.spilled_blocks, 0u)
        << tiles.stats.fragments << " fragments over " << blocks_of(32) << " blocks of " << capacity;
    EXPECT_GT(tiles.stats.block_stats.peak_fragments, capacity);
    EXPECT_EQ(tiles.stats.block_stats.rewalked_blocks, 0u);
    EXPECT_EQ(tiles.stats.rasterizations, 2);
    const VisibilityMap rewalked = build_with(*vulkan, req, {true, 0, 0});
    expect_same_map((name + ", re-walked").c_str(), rewalked, passes);
    EXPECT_EQ(rewalked.stats.block_stats.rewalked_blocks, tiles.stats.block_stats.spilled_blocks);
    // dc: range, cluster means, cluster spread, histogram; dc-plus (by default): range, two Lloyd steps.
    EXPECT_EQ(rewalked.stats.rasterizations, m == Method::Dc ? 4 : 3);
  }
}

// dc-plus over its choices (uniform or quantile centres of 4 to 64 slices, 1 to 3 Lloyd steps,
// Gaussian or ramp, fp32 or q16, no bits, equal or front cells, K 1 to 8): the tile program's map
// is the dispatch per pass's to the bit, and still so with every block's lists spilled or
// re-walked. At 64^2 the dense part of the cloud spills some blocks of their own.
TEST(VulkanTilePrograms, DcPlusChoicesGiveTheSameMaps) {
  SKIP_WITHOUT_TILE_PROGRAMS();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  struct Choice {
    int K, init, slices, lloyd, reconstruction, storage, occupancy;
  };
  const std::vector<Choice> choices = {
      {8, 1, 64, 2, 1, 1, 2}, {8, 0, 64, 2, 1, 1, 2}, {4, 1, 4, 1, 0, 0, 1}, {3, 1, 17, 3, 1, 0, 0},
      {1, 1, 64, 2, 0, 1, 2}, {8, 0, 64, 3, 0, 0, 0}, {6, 1, 16, 1, 1, 1, 1}, {2, 0, 64, 1, 0, 1, 2}};
  for (size_t i = 0; i < choices.size(); ++i) {
    const Choice& c = choices[i];
    hs::Settings st = hs_test::settings(64, 0.75f);
    st.dcplus_clusters = c.K, st.dcplus_init = c.init, st.dcplus_init_slices = c.slices;
    st.dcplus_lloyd_steps = c.lloyd, st.dcplus_reconstruction = c.reconstruction;
    st.dcplus_storage = c.storage, st.dcplus_occupancy = c.occupancy;
    const std::string name = "dc-plus K" + std::to_string(c.K) +
                             (c.init ? " quantile " + std::to_string(c.slices) : std::string(" uniform")) +
                             " lloyd " + std::to_string(c.lloyd) + (c.reconstruction ? " gauss" : " ramp") +
                             (c.storage ? " q16" : " fp32") + " occ " + std::to_string(c.occupancy);
    const hs::Light light = i % 2 ? hs_test::point_light(glm::vec3(0.5f, -0.4f, 4.0f))
                                  : hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f)));
    const hs::BuildRequest req = request({&cloud}, light, st, Method::DcPlus);
    const VisibilityMap passes = build_with(*vulkan, req, {false, 0});
    const VisibilityMap tiles = build_with(*vulkan, req, {});
    expect_same_map(name.c_str(), tiles, passes);
    EXPECT_EQ(tiles.stats.rasterizations, 2);
    EXPECT_EQ(passes.stats.geometry_passes, 1 + c.lloyd + (c.reconstruction == 0 ? 1 : 0));
    if (i % 3 == 0) {  // every block with more than one fragment spilled, then re-walked
      expect_same_map((name + ", budget 1 spilled").c_str(), build_with(*vulkan, req, {true, 1}), passes);
      const VisibilityMap rewalked = build_with(*vulkan, req, {true, 1, 0});
      expect_same_map((name + ", budget 1 re-walked").c_str(), rewalked, passes);
      EXPECT_GT(rewalked.stats.block_stats.rewalked_blocks, blocks_of(64) / 2);
    }
  }
}

}  // namespace

#endif  // HS_HAVE_VULKAN
