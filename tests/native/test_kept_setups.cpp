// The CPU backend's kept light setups (cpu_backend.h: KeptLightSetups): a build inside a frame
// whose hair, light, resolution and raster settings are those of an earlier frame's build re-uses
// that build's view, projected strands and tile lists, and a view whose meshes and projection are
// unchanged re-uses their opaque depth. The maps must be a fresh build's to the bit, and any
// change to those inputs must build afresh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/vec3.hpp>

#include "cpu/cpu_backend.h"
#include "backend/build_request.h"
#include "cpu/triangle_raster.h"
#include "render/renderer.h"
#include "select/backend_select.h"
#include "shadow/method.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;
using hs::VisibilityMap;

bool has_pass(const VisibilityMap& map, const std::string& name) {
  return std::any_of(map.stats.passes.begin(), map.stats.passes.end(),
                     [&](const hs::PassTiming& p) { return p.name == name; });
}

template <class V>
bool same_bytes(const V& a, const V& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0);
}

// A map against a build with nothing kept: texels, opaque depth and view the same to the bit.
void expect_fresh_build(const VisibilityMap& map, const hs::BuildRequest& req) {
  const VisibilityMap fresh = hs::cpu::build_visibility(req);
  EXPECT_TRUE(has_pass(fresh, "setup"));
  EXPECT_TRUE(same_bytes(map.texels, fresh.texels));
  EXPECT_TRUE(same_bytes(map.opaque_depth, fresh.opaque_depth));
  EXPECT_EQ(map.view.describe(), fresh.view.describe());
  EXPECT_EQ(map.stats.fragments, fresh.stats.fragments);
}

// A square of two triangles across the cloud's middle, facing +z.
hs::Mesh middle_square(float z) {
  hs::Mesh m;
  m.positions = {{-0.6f, -0.6f, z}, {0.6f, -0.6f, z}, {0.6f, 0.6f, z}, {-0.6f, 0.6f, z}};
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// One build in its own frame, as render::render runs them.
VisibilityMap frame_build(hs::cpu::CpuBackend& backend, const hs::BuildRequest& req) {
  backend.begin_frame();
  VisibilityMap map = backend.build_visibility(req);
  backend.end_frame();
  return map;
}

hs::BuildRequest request(const hs::Strands& hair, const hs::Mesh& mesh, const hs::Light& light, Method method) {
  hs::BuildRequest req;
  req.hair = {&hair};
  req.meshes = {&mesh};
  req.light = light;
  req.settings = hs_test::settings(128, 1.0f);
  req.method = method;
  return req;
}

// The smallest memory_limit_mb (the settings allow 16 and more) at which `req` builds with nothing
// kept; 0 if none up to 256 does.
int smallest_limit_mb(hs::BuildRequest req) {
  for (int mb = 16; mb <= 256; ++mb) {
    req.settings.memory_limit_mb = mb;
    try {
      hs::cpu::build_visibility(req);
      return mb;
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::OutOfMemory) << e.what();
    }
  }
  return 0;
}

TEST(KeptSetups, ReusedBuildEqualsFreshBuild) {
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 51, 0.005f, 0.5f);
  const hs::Mesh mesh = middle_square(0.1f);
  for (const hs::Light& light : {hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f))),
                                 hs_test::point_light(glm::vec3(-1.0f, -1.2f, 1.7f))}) {
    SCOPED_TRACE(light.type == hs::LightType::Sun ? "sun" : "point light");
    hs::cpu::CpuBackend backend;
    const VisibilityMap first = frame_build(backend, request(cloud, mesh, light, Method::Dc));
    EXPECT_TRUE(has_pass(first, "setup"));
    EXPECT_TRUE(has_pass(first, "mesh depth"));
    ASSERT_GT(first.stats.fragments, 10000u);
    // The same request, then other methods (their settings change, the hair and the light do not).
    for (Method m : {Method::Dc, Method::Dom, Method::DcFused, Method::Exact}) {
      SCOPED_TRACE(hs::method_name(m));
      const hs::BuildRequest req = request(cloud, mesh, light, m);
      const VisibilityMap map = frame_build(backend, req);
      EXPECT_TRUE(has_pass(map, "setup (kept)"));
      EXPECT_TRUE(has_pass(map, "mesh depth (kept)"));
      expect_fresh_build(map, req);
      if (m == Method::Exact) {
        const VisibilityMap fresh = hs::cpu::build_visibility(req);
        EXPECT_TRUE(same_bytes(map.exact_depth, fresh.exact_depth));
        EXPECT_TRUE(same_bytes(map.exact_optical_depth, fresh.exact_optical_depth));
      }
    }
    // Outside a frame nothing is kept or re-used.
    const VisibilityMap outside = backend.build_visibility(request(cloud, mesh, light, Method::Dc));
    EXPECT_TRUE(has_pass(outside, "setup"));
    EXPECT_TRUE(has_pass(outside, "mesh depth"));
  }
}

// The backend the CLI and the C API make for "cpu" keeps them too (its frames reach the CPU).
TEST(KeptSetups, TheSelectedCpuBackendKeepsThem) {
  const hs::Strands cloud = hs_test::make_cloud(200, 16, 57, 0.005f, 0.5f);
  const hs::Mesh mesh = middle_square(0.1f);
  const std::unique_ptr<hs::Backend> backend = hs::create_backend("cpu");
  const hs::BuildRequest req = request(cloud, mesh, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), Method::Dc);
  for (int frame = 0; frame < 2; ++frame) {
    const hs::FrameScope scope(*backend);
    const VisibilityMap map = backend->build_visibility(req);
    EXPECT_TRUE(has_pass(map, frame ? "setup (kept)" : "setup")) << frame;
    EXPECT_TRUE(has_pass(map, frame ? "mesh depth (kept)" : "mesh depth")) << frame;
    if (frame) expect_fresh_build(map, req);
  }
}

TEST(KeptSetups, ChangedInputsBuildAfresh) {
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 53, 0.005f, 0.5f);
  const hs::Mesh mesh = middle_square(0.1f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f)));
  hs::cpu::CpuBackend backend;
  const hs::BuildRequest base = request(cloud, mesh, light, Method::Dc);
  frame_build(backend, base);
  ASSERT_TRUE(has_pass(frame_build(backend, base), "setup (kept)"));

  // Each case builds in a frame: `stages` are among its stages (a "(kept)" one reused, a plain one
  // built afresh), and the map equals a fresh build's.
  const auto expect_build = [&](const char* what, const hs::BuildRequest& req,
                                std::initializer_list<const char*> stages) {
    SCOPED_TRACE(what);
    const VisibilityMap map = frame_build(backend, req);
    for (const char* stage : stages) EXPECT_TRUE(has_pass(map, stage)) << stage;
    expect_fresh_build(map, req);
  };
  hs::BuildRequest req;
  // The meshes alone changed: the hair's view and lists stay (they do not depend on the meshes).
  expect_build("mesh moved", request(cloud, middle_square(0.0f), light, Method::Dc), {"setup (kept)", "mesh depth"});
  req = base;
  req.settings.mesh_bias = 0.02f;
  expect_build("mesh bias", req, {"setup (kept)", "mesh depth"});
  // One point of one strand moved (an artist's groom), inside the fitted view.
  hs::Strands groomed = cloud;
  groomed.points[groomed.points.size() / 2] += glm::vec3(0.0f, 0.0f, 1e-4f);
  expect_build("hair moved", request(groomed, mesh, light, Method::Dc), {"setup"});
  // Its opacity only: the view and the meshes' depth stay, the projected strands do not.
  hs::Strands fainter = cloud;
  fainter.opacity[0] *= 0.5f;
  expect_build("hair opacity", request(fainter, mesh, light, Method::Dc), {"setup", "mesh depth (kept)"});
  expect_build("light direction",
               request(cloud, mesh, hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.21f, -1.0f))), Method::Dc),
               {"setup", "mesh depth"});
  req = base;
  req.settings.shadow_resolution = 96;
  expect_build("resolution", req, {"setup", "mesh depth"});
  req = base;
  req.settings.kernel_width = 1.5f;
  expect_build("kernel width", req, {"setup"});
  // Five other setups since: the first request's was dropped (at most 4 kept), and is built again.
  const VisibilityMap again = frame_build(backend, base);
  EXPECT_TRUE(has_pass(again, "setup"));
  expect_fresh_build(again, base);
}

// The kept state is bounded by half the memory limit of the build that keeps it, and by 4 entries
// of each kind.
TEST(KeptSetups, BoundedByTheMemoryLimit) {
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 55, 0.005f, 0.5f);
  const hs::Mesh mesh = middle_square(0.1f);
  hs::cpu::KeptLightSetupsPtr kept = hs::cpu::make_kept_light_setups();
  hs::BuildRequest req = request(cloud, mesh, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), Method::Depth);
  uint64_t most = 0;
  // Per view 1 MiB (512^2) or 4 MiB (1024^2) of opaque depth, besides the lists: 16 MiB keeps two.
  for (const auto& [limit_mb, resolution] : {std::pair{64, 512}, std::pair{16, 1024}}) {
    req.settings.memory_limit_mb = limit_mb;
    req.settings.shadow_resolution = resolution;
    for (int i = 0; i < 6; ++i) {
      req.light.direction = glm::normalize(glm::vec3(0.05f * float(i), 0.01f * float(limit_mb), -1.0f));
      hs::cpu::build_visibility(req, nullptr, kept.get());
      const uint64_t bytes = hs::cpu::kept_bytes(*kept);
      EXPECT_LE(bytes, (uint64_t(limit_mb) << 20) / 2) << limit_mb << " MiB, build " << i;
      most = std::max(most, bytes);
    }
  }
  EXPECT_GT(most, uint64_t(4) << 20);  // with 64 MiB, 4 views' worth
}

// The kept state counts against the memory limit of the builds beside it: a build that fits the
// limit alone but not beside what is kept for another light drops the kept state and succeeds (its
// map a fresh build's); with room to spare, the kept state stays.
TEST(KeptSetups, ABuildThatDoesNotFitBesideThemDropsThem) {
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 59, 0.005f, 0.5f);
  const hs::Mesh mesh = middle_square(0.1f);
  // B: a dc map at 1024^2 (36 MiB of texels), given the smallest limit it builds within alone.
  hs::BuildRequest b = request(cloud, mesh, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), Method::Dc);
  b.settings.shadow_resolution = 1024;
  const int fits_mb = smallest_limit_mb(b);
  ASSERT_GT(fits_mb, 16);
  // A: a depth map of another light at the same resolution, its lists and 4 MiB of mesh depth kept
  // (more than the at most 1 MiB that B leaves of its smallest limit).
  hs::BuildRequest a = request(cloud, mesh, hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f))), Method::Depth);
  a.settings.shadow_resolution = 1024;
  for (const int extra_mb : {0, 32}) {
    SCOPED_TRACE(extra_mb ? "room to spare" : "no room beside the kept state");
    a.settings.memory_limit_mb = b.settings.memory_limit_mb = fits_mb + extra_mb;
    hs::cpu::KeptLightSetupsPtr kept = hs::cpu::make_kept_light_setups();
    hs::cpu::build_visibility(a, nullptr, kept.get());
    ASSERT_GT(hs::cpu::kept_bytes(*kept), uint64_t(4) << 20);
    const VisibilityMap map = hs::cpu::build_visibility(b, nullptr, kept.get());
    expect_fresh_build(map, b);
    const VisibilityMap again = hs::cpu::build_visibility(a, nullptr, kept.get());
    EXPECT_TRUE(has_pass(again, extra_mb ? "setup (kept)" : "setup"));
    EXPECT_TRUE(has_pass(again, extra_mb ? "mesh depth (kept)" : "mesh depth"));
  }
}

// The camera view's kept buffers and eye work count against a light build's limit as well: a build
// that fits alone but not beside them drops them (the next frame redoes its eye work), and with
// room to spare they stay (the next frame reuses its eye work).
TEST(KeptSetups, ALightBuildThatDoesNotFitBesideTheCameraViewDropsIt) {
  const hs::Scene scene = hs_test::camera_scene(hs_test::make_cloud(300, 16, 61, 0.005f, 0.5f));
  hs::RenderSettings rs;
  rs.width = 640;  // the camera view keeps some 30 MiB of full-size buffers
  rs.height = 360;
  hs::Settings st;
  st.shadow_resolution = 128;

  const hs::Mesh mesh = middle_square(0.1f);
  hs::BuildRequest b = request(scene.hair[0].strands, mesh, hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), Method::Dc);
  b.settings.shadow_resolution = 1024;
  const int fits_mb = smallest_limit_mb(b);
  ASSERT_GT(fits_mb, 16);
  for (const int extra_mb : {0, 512}) {
    SCOPED_TRACE(extra_mb ? "room to spare" : "no room beside the camera view");
    hs::cpu::CpuBackend backend;
    hs::render::MapCache cache;
    const hs::render::RenderOutput first = hs::render::render(scene, rs, st, backend, nullptr, &cache);
    EXPECT_FALSE(first.eye_reused);
    b.settings.memory_limit_mb = fits_mb + extra_mb;
    expect_fresh_build(frame_build(backend, b), b);
    const hs::render::RenderOutput next = hs::render::render(scene, rs, st, backend, nullptr, &cache);
    EXPECT_EQ(next.eye_reused, extra_mb != 0);
    EXPECT_EQ(next.rgba.size(), first.rgba.size());
    EXPECT_TRUE(std::equal(next.rgba.begin(), next.rgba.end(), first.rgba.begin()));
  }
}

// The camera view runs within the limit less the light setups kept beside it: a frame whose camera
// view fits the limit alone but not beside this frame's kept setups drops them and renders the
// same image; with room to spare they stay. The smallest limit at which the frame renders is where
// the camera view binds (1280x720 needs far more than a 1024^2 depth build), and the kept setups
// there (4 MiB of mesh depth) exceed the search's 1 MiB step.
TEST(KeptSetups, ACameraViewThatDoesNotFitBesideThemDropsThem) {
  hs::Scene scene = hs_test::camera_scene(hs_test::make_cloud(300, 16, 63, 0.005f, 0.5f));
  scene.meshes.push_back(middle_square(-0.3f));
  hs::RenderSettings rs;
  rs.width = 1280;
  rs.height = 720;
  rs.method = "depth";
  hs::Settings st;
  st.shadow_resolution = 1024;
  const auto renders = [&](int limit_mb, hs::cpu::CpuBackend& backend, hs::render::RenderOutput* out) {
    hs::Settings s = st;
    s.memory_limit_mb = limit_mb;
    try {
      hs::render::RenderOutput r = hs::render::render(scene, rs, s, backend);
      if (out) *out = std::move(r);
      return true;
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::OutOfMemory) << e.what();
      return false;
    }
  };
  hs::cpu::CpuBackend generous;
  hs::render::RenderOutput reference;
  ASSERT_TRUE(renders(4096, generous, &reference));
  ASSERT_GT(generous.kept_setup_bytes(), uint64_t(4) << 20);
  // The smallest limit (in [16, 4096] MB) at which a fresh backend renders the frame.
  int lo = 16, hi = 4096;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    hs::cpu::CpuBackend fresh;
    if (renders(mid, fresh, nullptr)) hi = mid;
    else lo = mid + 1;
  }
  const int fits_mb = lo;
  ASSERT_GT(fits_mb, 64);  // the camera view binds, not the 1024^2 depth build
  for (const int extra_mb : {0, 64}) {
    SCOPED_TRACE(extra_mb ? "room to spare" : "no room beside the kept setups");
    hs::cpu::CpuBackend backend;
    hs::render::RenderOutput out;
    ASSERT_TRUE(renders(fits_mb + extra_mb, backend, &out));
    EXPECT_EQ(backend.kept_setup_bytes() > 0, extra_mb != 0);
    ASSERT_EQ(out.rgba.size(), reference.rgba.size());
    EXPECT_TRUE(std::equal(out.rgba.begin(), out.rgba.end(), reference.rgba.begin()));
    // The failed first try's stages are not reported beside the second's.
    for (size_t i = 0; i < out.timings.size(); ++i)
      for (size_t j = i + 1; j < out.timings.size(); ++j) EXPECT_NE(out.timings[i].name, out.timings[j].name);
  }
}

// The light view's depth-only raster against the surface raster it replaced there (depth + bias
// where a triangle covers the texel, kNoOccluderDepth elsewhere), to the bit: a soup of random
// triangles, some crossing each other, seen by a sun and by a point light close enough that some
// are clipped at it.
TEST(LightMeshDepth, SameAsTheSurfaceRaster) {
  hs_test::Rng rng(59);
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  for (int t = 0; t < 400; ++t) {
    const glm::vec3 c(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    for (int v = 0; v < 3; ++v) {
      indices.push_back(uint32_t(positions.size()));
      positions.push_back(c + 0.3f * glm::vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)));
    }
  }
  const std::vector<glm::vec3> fit = {{-1, -1, -1}, {1, 1, 1}, {-1, 1, -1}, {1, -1, 1}};
  for (const hs::Light& light : {hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.2f, -1.0f))),
                                 hs_test::point_light(glm::vec3(0.2f, -0.1f, 4.0f))}) {
    SCOPED_TRACE(light.type == hs::LightType::Sun ? "sun" : "point light");
    const hs::RasterProjection proj = hs::LightView::fit(light, fit, 200).raster_projection();
    const float clip_z = hs::light_mesh_clip_z(proj.far_z), bias = 0.01f;
    const hs::LargeVector<hs::cpu::SurfaceSample> s = hs::cpu::rasterize_triangles(positions, indices, proj, clip_z, false);
    std::vector<float> depth(s.size());
    hs::cpu::rasterize_triangle_depth(positions, indices, proj, clip_z, bias, hs::kNoOccluderDepth, depth.data());
    size_t covered = 0, differ = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      const float want = s[i].triangle == ~0u ? hs::kNoOccluderDepth : s[i].depth + bias;
      covered += s[i].triangle != ~0u;
      differ += std::memcmp(&want, &depth[i], sizeof want) != 0;
    }
    EXPECT_GT(covered, s.size() / 4);
    EXPECT_EQ(differ, 0u);
  }
}

}  // namespace
