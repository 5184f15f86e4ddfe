// Fault injection through the public API on both backends (CPU, and Vulkan where a device exists,
// lavapipe in `make test`): an allocation refused by the memory limit at every method and in a
// render, and a cancel landing at every point of a build and a render (a sweep of delays). Each
// failure must be a clear status with a message, and the context must stay usable: the next call
// succeeds. A real allocation failure (an address-space limit) is tested through the CLI
// (tests/cli/test_cli.sh).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "api/testing_hooks.h"
#include "hairshadow.h"
#include "shadow/method.h"
#include "shadow/method_plan.h"
#include "test_scenes.h"

namespace {

using hs_test::api::last_message;
using hs_test::api::render_desc;

const char* const kMethods[] = {"dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth"};

// A ball of strands, a sun, a camera in front at (0, -4, 0): everything a build and a render need.
struct Scene {
  hs_test::api::Ball hair;
  explicit Scene(int n) : hair(n) {}
  // A context on `backend` holding the scene, or nullptr with the reason in *why.
  HSContext context(const char* backend, std::string* why) const {
    const HSCameraDesc camera = hs_test::api::camera_at(0.0f, -4.0f, 0.0f);
    return hs_test::api::context_with(backend, hair.desc(), hs_test::api::sun_desc(0.2f, 1.0f, -0.3f), &camera, why);
  }
};

class Faults : public ::testing::TestWithParam<const char*> {
 protected:
  // The context for the backend under test, or a skip where it has no device.
  HSContext make(const Scene& scene) {
    std::string why;
    HSContext ctx = scene.context(GetParam(), &why);
    if (!ctx && std::string(GetParam()) == "vulkan" && why.find("Vulkan") != std::string::npos) return nullptr;
    EXPECT_NE(ctx, nullptr) << why;
    return ctx;
  }
};

// Every method's build and a render refused by the allocation limit, each with its message; the
// same context then builds and renders within the limit.
TEST_P(Faults, MemoryLimitAtEveryMethodAndInARenderThenUsable) {
  const Scene scene(300);
  HSContext ctx = make(scene);
  if (!ctx) GTEST_SKIP() << "no Vulkan device";
  ASSERT_HS_OK(hsContextSetInt(ctx, "memory_limit_mb", 16));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 8192));  // 64 M texels: every method > 16 MB
  for (const char* method : kMethods) {
    HSVisibility vis = nullptr;
    EXPECT_EQ(hsBuildVisibility(ctx, 0, method, &vis), HS_ERROR_OUT_OF_MEMORY) << method;
    EXPECT_NE(last_message().find("memory_limit_mb"), std::string::npos) << method;
    EXPECT_EQ(vis, nullptr);
    // Usable at once: the same method within the limit.
    ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
    ASSERT_HS_OK(hsBuildVisibility(ctx, 0, method, &vis));
    ASSERT_HS_OK(hsVisibilityRelease(vis));
    ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 8192));
  }
  HSImage image = nullptr;
  HSRenderDesc big = render_desc(16384, 16384);  // 268 M pixels: the image buffers alone > 16 MB
  EXPECT_EQ(hsRender(ctx, &big, &image), HS_ERROR_OUT_OF_MEMORY);
  EXPECT_NE(last_message().find("memory_limit_mb"), std::string::npos);
  EXPECT_EQ(image, nullptr);
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  const HSRenderDesc small = render_desc(32, 24);
  ASSERT_HS_OK(hsRender(ctx, &small, &image));
  int32_t w = 0, h = 0;
  ASSERT_HS_OK(hsImageGetSize(image, &w, &h));
  EXPECT_EQ(w, 32);
  EXPECT_EQ(h, 24);
  ASSERT_HS_OK(hsImageRelease(image));
  ASSERT_HS_OK(hsContextRelease(ctx));
}

// A cancel at a sweep of moments (before the call enters, during every stage, after it ended):
// each call ends HS_OK or HS_ERROR_CANCELLED, never anything else, and the next call succeeds.
// The sweep is in microseconds from the call's start, x4 each step: it crosses every pass of a build
// (and every stage of a render) whatever their lengths on this machine.
TEST_P(Faults, CancelAtEveryMomentOfABuildAndARenderThenUsable) {
  const Scene scene(1000);
  HSContext ctx = make(scene);
  if (!ctx) GTEST_SKIP() << "no Vulkan device";
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 256));
  int cancelled = 0, completed = 0;
  for (int kind = 0; kind < 2; ++kind) {
    for (int delay_us = 0; delay_us <= (1 << 20); delay_us = delay_us ? delay_us * 4 : 1) {
      std::atomic<bool> started{false};
      HSStatus status = HS_OK;
      HSVisibility vis = nullptr;
      HSImage image = nullptr;
      std::thread worker([&] {
        started.store(true);
        const HSRenderDesc r = render_desc(32, 24);
        status = kind == 0 ? hsBuildVisibility(ctx, 0, "dc", &vis) : hsRender(ctx, &r, &image);
        if (status != HS_OK) last_message();
      });
      while (!started.load()) std::this_thread::yield();
      std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
      ASSERT_HS_OK(hsContextCancel(ctx));
      worker.join();
      ASSERT_TRUE(status == HS_OK || status == HS_ERROR_CANCELLED) << "status " << status << " at " << delay_us << " us";
      (status == HS_OK ? completed : cancelled)++;
      if (vis) ASSERT_HS_OK(hsVisibilityRelease(vis));
      if (image) ASSERT_HS_OK(hsImageRelease(image));
      // Usable: an uncancelled call right after.
      ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "depth", &vis));
      ASSERT_HS_OK(hsVisibilityRelease(vis));
      if (status == HS_OK && delay_us > 2000) break;  // later cancels land after the end, too
    }
  }
  EXPECT_GT(cancelled, 0) << "no cancel landed inside a call";
  ASSERT_HS_OK(hsContextRelease(ctx));
}

// V of `vis` at a line of points through the hair (the ball of strands is about the origin).
std::vector<float> visibility_line(HSVisibility vis) {
  std::vector<float> points;
  for (int i = 0; i < 64; ++i) points.insert(points.end(), {-0.9f + 1.8f * float(i) / 63.0f, 0.1f, -0.2f});
  const HSBuffer buf{points.data(), 3 * sizeof(float), 64, HS_FORMAT_FLOAT3, 0};
  std::vector<float> v(64, -1.0f);
  EXPECT_EQ(hsVisibilityEvaluate(vis, &buf, v.data(), 1), HS_OK);
  return v;
}

// A failure injected at every pass of every method (core/fault_injection.h, through
// api/testing_hooks.h: as if an allocation
// failed there: the CPU's tile stages, the device's dispatches), baselines included where the
// backend builds them: each build returns HS_ERROR_OUT_OF_MEMORY naming the pass and no handle,
// and the same context then builds the method again, V equal to the bit to a build before.
TEST_P(Faults, InjectedAtEveryPassOfEveryMethodThenUsable) {
  const Scene scene(300);
  HSContext ctx = make(scene);
  if (!ctx) GTEST_SKIP() << "no Vulkan device";
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  std::vector<hs::Method> methods = hs::all_methods();
  for (hs::Method m : hs::baseline_methods()) methods.push_back(m);
  int injected = 0;
  for (hs::Method m : methods) {
    const char* name = hs::method_name(m);
    HSVisibility vis = nullptr;
    const HSStatus first = hsBuildVisibility(ctx, 0, name, &vis);
    if (first == HS_ERROR_UNSUPPORTED) continue;  // the Vulkan backend refuses the CPU-only baselines
    ASSERT_HS_OK(first);
    const std::vector<float> reference = visibility_line(vis);
    ASSERT_HS_OK(hsVisibilityRelease(vis));
    // The context's settings are the defaults but the resolution, which no plan depends on.
    for (const hs::PassPlan& pass : hs::method_plan(m, hs::Settings{}).passes) {
      SCOPED_TRACE(std::string(name) + " / " + pass.name);
      hsTestingArmFault(pass.name);  // the library's own hook (a static copy here would miss)
      vis = nullptr;
      EXPECT_EQ(hsBuildVisibility(ctx, 0, name, &vis), HS_ERROR_OUT_OF_MEMORY);
      const bool fired = hsTestingFaultFired() != 0;
      hsTestingArmFault(nullptr);
      EXPECT_TRUE(fired) << "the pass has no fault point on this backend";
      EXPECT_EQ(vis, nullptr);
      EXPECT_NE(last_message().find(std::string("injected fault in the '") + pass.name + "' pass"), std::string::npos)
          << last_message();
      ASSERT_HS_OK(hsBuildVisibility(ctx, 0, name, &vis));
      EXPECT_EQ(visibility_line(vis), reference);
      ASSERT_HS_OK(hsVisibilityRelease(vis));
      ++injected;
    }
  }
  EXPECT_GE(injected, 26);  // at least the 26 passes of the nine methods both backends build

  // A render: its light maps (dc) and its camera view (dc-fused in eye space, then "resolve"), each
  // pass failed in turn (a pass both have fails in the first to run); the next render's visibility
  // equals the first's to the bit.
  const HSRenderDesc desc = render_desc(48, 32);
  const auto visibility_image = [&](std::vector<float>& out) {
    HSImage image = nullptr;
    ASSERT_HS_OK(hsRender(ctx, &desc, &image));
    out.assign(48 * 32, -1.0f);
    ASSERT_HS_OK(hsImageGetChannel(image, "visibility", out.data(), out.size()));
    ASSERT_HS_OK(hsImageRelease(image));
  };
  std::vector<float> reference, again;
  visibility_image(reference);
  std::vector<std::string> passes;
  for (const hs::PassPlan& p : hs::method_plan(hs::Method::Dc, hs::Settings{}).passes) passes.push_back(p.name);
  for (const hs::PassPlan& p : hs::method_plan(hs::Method::DcFused, hs::Settings{}).passes) passes.push_back(p.name);
  passes.push_back("resolve");
  for (const std::string& pass : passes) {
    SCOPED_TRACE("render / " + pass);
    ASSERT_HS_OK(hsContextDropMaps(ctx));  // else the light maps are kept from the render before
    hsTestingArmFault(pass.c_str());
    HSImage image = nullptr;
    EXPECT_EQ(hsRender(ctx, &desc, &image), HS_ERROR_OUT_OF_MEMORY);
    const bool fired = hsTestingFaultFired() != 0;
    hsTestingArmFault(nullptr);
    EXPECT_TRUE(fired);
    EXPECT_EQ(image, nullptr);
    EXPECT_NE(last_message().find("injected fault in the '" + pass + "' pass"), std::string::npos) << last_message();
    visibility_image(again);
    EXPECT_EQ(again, reference);
  }
  ASSERT_HS_OK(hsContextRelease(ctx));
}

INSTANTIATE_TEST_SUITE_P(Backends, Faults, ::testing::Values("cpu", "vulkan"),
                         [](const ::testing::TestParamInfo<const char*>& backend) { return std::string(backend.param); });

}  // namespace
