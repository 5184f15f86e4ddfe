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

#include "hairshadow.h"

namespace {

std::string last_message() {
  const char* m = nullptr;
  hsGetLastError(&m);
  return m ? m : "";
}

#define ASSERT_OK(call)                                                  \
  do {                                                                   \
    const HSStatus s_ = (call);                                          \
    ASSERT_EQ(s_, HS_OK) << #call << ": " << (s_ ? last_message() : ""); \
  } while (0)

HSBuffer buffer(const void* data, size_t count, HSFormat format) {
  HSBuffer b;
  std::memset(&b, 0, sizeof b);
  b.data = data;
  b.count = count;
  b.format = format;
  return b;
}

const char* const kMethods[] = {"dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth"};

// A ball of strands, a sun, a camera in front: everything a build and a render need.
struct Scene {
  std::vector<float> xyz;
  std::vector<uint32_t> offsets{0};
  explicit Scene(int n) {
    for (int s = 0; s < n; ++s) {
      const float u = (float(s) + 0.5f) / float(n), z = 1.0f - 2.0f * u, r = std::sqrt(1.0f - z * z);
      const float a = 2.399963f * float(s);
      for (int i = 0; i < 4; ++i) {
        const float t = 0.6f + 0.1f * float(i);
        xyz.insert(xyz.end(), {t * r * std::cos(a), t * r * std::sin(a), t * z});
      }
      offsets.push_back(uint32_t(xyz.size() / 3));
    }
  }
  // A context on `backend` holding the scene, or nullptr with the reason in *why.
  HSContext context(const char* backend, std::string* why) const {
    HSContext ctx = nullptr;
    if (hsContextCreate(backend, &ctx) != HS_OK) {
      *why = last_message();
      return nullptr;
    }
    HSHairDesc d;
    std::memset(&d, 0, sizeof d);
    d.points = buffer(xyz.data(), xyz.size() / 3, HS_FORMAT_FLOAT3);
    d.strand_offsets = buffer(offsets.data(), offsets.size(), HS_FORMAT_UINT32);
    d.default_radius = 0.004f;
    d.default_opacity = 0.6f;
    HSLightDesc l;
    std::memset(&l, 0, sizeof l);
    l.type = HS_LIGHT_SUN;
    l.direction[0] = 0.2f, l.direction[1] = 1.0f, l.direction[2] = -0.3f;
    l.color[0] = l.color[1] = l.color[2] = 1.0f;
    l.power = 3.0f;
    HSCameraDesc c;
    std::memset(&c, 0, sizeof c);
    c.type = HS_CAMERA_PERSPECTIVE;
    // At (0, -4, 0) looking along +Y (Blender: the camera looks down its local -Z).
    const float m[16] = {1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, -4, 0, 1};
    std::memcpy(c.camera_to_world, m, sizeof m);
    c.lens_mm = 50, c.sensor_width_mm = 36, c.sensor_height_mm = 24, c.clip_start = 0.1f, c.clip_end = 100;
    if (hsContextAddHair(ctx, &d, nullptr) != HS_OK || hsContextAddLight(ctx, &l, nullptr) != HS_OK ||
        hsContextSetCamera(ctx, &c) != HS_OK) {
      *why = last_message();
      hsContextRelease(ctx);
      return nullptr;
    }
    return ctx;
  }
};

HSRenderDesc render_desc(int w, int h) {
  HSRenderDesc r;
  std::memset(&r, 0, sizeof r);
  r.width = w, r.height = h;
  r.ambient = 0.05f;
  return r;
}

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
  ASSERT_OK(hsContextSetInt(ctx, "memory_limit_mb", 16));
  ASSERT_OK(hsContextSetInt(ctx, "shadow_resolution", 8192));  // 64 M texels: every method > 16 MB
  for (const char* method : kMethods) {
    HSVisibility vis = nullptr;
    EXPECT_EQ(hsBuildVisibility(ctx, 0, method, &vis), HS_ERROR_OUT_OF_MEMORY) << method;
    EXPECT_NE(last_message().find("memory_limit_mb"), std::string::npos) << method;
    EXPECT_EQ(vis, nullptr);
    // Usable at once: the same method within the limit.
    ASSERT_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
    ASSERT_OK(hsBuildVisibility(ctx, 0, method, &vis));
    ASSERT_OK(hsVisibilityRelease(vis));
    ASSERT_OK(hsContextSetInt(ctx, "shadow_resolution", 8192));
  }
  HSImage image = nullptr;
  HSRenderDesc big = render_desc(16384, 16384);  // 268 M pixels: the image buffers alone > 16 MB
  EXPECT_EQ(hsRender(ctx, &big, &image), HS_ERROR_OUT_OF_MEMORY);
  EXPECT_NE(last_message().find("memory_limit_mb"), std::string::npos);
  EXPECT_EQ(image, nullptr);
  ASSERT_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  const HSRenderDesc small = render_desc(32, 24);
  ASSERT_OK(hsRender(ctx, &small, &image));
  int32_t w = 0, h = 0;
  ASSERT_OK(hsImageGetSize(image, &w, &h));
  EXPECT_EQ(w, 32);
  EXPECT_EQ(h, 24);
  ASSERT_OK(hsImageRelease(image));
  ASSERT_OK(hsContextRelease(ctx));
}

// A cancel at a sweep of moments (before the call enters, during every stage, after it ended):
// each call ends HS_OK or HS_ERROR_CANCELLED, never anything else, and the next call succeeds.
// The sweep is in microseconds from the call's start, x4 each step: it crosses every pass of a build
// (and every stage of a render) whatever their lengths on this machine.
TEST_P(Faults, CancelAtEveryMomentOfABuildAndARenderThenUsable) {
  const Scene scene(1000);
  HSContext ctx = make(scene);
  if (!ctx) GTEST_SKIP() << "no Vulkan device";
  ASSERT_OK(hsContextSetInt(ctx, "shadow_resolution", 256));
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
      ASSERT_OK(hsContextCancel(ctx));
      worker.join();
      ASSERT_TRUE(status == HS_OK || status == HS_ERROR_CANCELLED) << "status " << status << " at " << delay_us << " us";
      (status == HS_OK ? completed : cancelled)++;
      if (vis) ASSERT_OK(hsVisibilityRelease(vis));
      if (image) ASSERT_OK(hsImageRelease(image));
      // Usable: an uncancelled call right after.
      ASSERT_OK(hsBuildVisibility(ctx, 0, "depth", &vis));
      ASSERT_OK(hsVisibilityRelease(vis));
      if (status == HS_OK && delay_us > 2000) break;  // later cancels land after the end, too
    }
  }
  EXPECT_GT(cancelled, 0) << "no cancel landed inside a call";
  ASSERT_OK(hsContextRelease(ctx));
}

INSTANTIATE_TEST_SUITE_P(Backends, Faults, ::testing::Values("cpu", "vulkan"),
                         [](const ::testing::TestParamInfo<const char*>& backend) { return std::string(backend.param); });

}  // namespace
