// The threading contract of hairshadow.h, exercised through the public header: concurrent calls on
// one context are refused (never raced), different contexts run concurrently, cancel and release
// may come from any thread at any time, and no release frees memory a running call still uses.
// These tests are the ones `make tsan` runs under ThreadSanitizer and `make sanitize` under
// AddressSanitizer (docs/RELIABILITY.md); in the plain build they check the outcomes.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "hairshadow.h"
#include "test_scenes.h"

namespace {

using hs_test::api::buffer;
using hs_test::api::last_message;
using Hair = hs_test::api::Ball;  // n strands from just inside a unit ball outwards

HSLightDesc sun() { return hs_test::api::sun_desc(0.0f, 0.0f, -1.0f); }

// Under ThreadSanitizer, TBB runs serially (threads = 1): Debian's libtbb is not instrumented, so
// TSan would report its scheduler's internals (tests/sanitizers/tsan.supp says why that is not
// suppressed). The application threads of each test still race on the API as in the plain build.
bool serial_under_tsan(HSContext ctx) {
#if defined(__SANITIZE_THREAD__)
  return hsContextSetInt(ctx, "threads", 1) == HS_OK;
#else
  (void)ctx;
  return true;
#endif
}

// A CPU context holding the ball and a sun, at `resolution`.
HSContext scene_context(int strands, int resolution) {
  std::string why;
  HSContext ctx = hs_test::api::context_with("cpu", Hair(strands).desc(), sun(), nullptr, &why);
  if (!ctx) ADD_FAILURE() << "scene_context: " << why;
  if (ctx && (hsContextSetInt(ctx, "shadow_resolution", resolution) != HS_OK || !serial_under_tsan(ctx))) {
    hsContextRelease(ctx);
    return nullptr;
  }
  return ctx;
}

// Polls `probe` until it is refused as busy (the build on the other thread is inside the library)
// or `done` is set. Returns the refusal's message, "" if none came.
template <class Probe>
std::string wait_until_busy(const Probe& probe, const std::atomic<bool>& done) {
  while (!done.load()) {
    if (probe() == HS_ERROR_INVALID_OPERATION) return last_message();
    std::this_thread::yield();
  }
  return "";
}

// A slow build: an exact reference at 4096^2 over 3000 strands takes seconds uncancelled (far
// longer under a sanitizer), so the other thread has time to see it busy.
constexpr int kSlowStrands = 3000, kSlowResolution = 4096;

// ---------------------------------------------------------------------------------------------
TEST(Threading, SecondCallOnABusyContextIsRefusedAndChangesNothing) {
  HSContext ctx = scene_context(kSlowStrands, kSlowResolution);
  ASSERT_NE(ctx, nullptr) << last_message();
  std::atomic<bool> done{false};
  HSStatus build_status = HS_OK;
  HSVisibility vis = nullptr;
  std::thread builder([&] {
    build_status = hsBuildVisibility(ctx, 0, "exact", &vis);
    done.store(true);
  });
  int64_t value = 0;
  const std::string get_refusal =
      wait_until_busy([&] { return hsContextGetInt(ctx, "shadow_resolution", &value); }, done);
  // Now the build is inside the library: a setter is refused and changes nothing.
  const HSStatus set_status = hsContextSetInt(ctx, "shadow_resolution", 128);
  const std::string refusal = set_status ? last_message() : "";
  ASSERT_HS_OK(hsContextCancel(ctx));
  builder.join();
  ASSERT_FALSE(refusal.empty()) << "the build finished before a second call was refused";
  EXPECT_NE(refusal.find("busy"), std::string::npos) << refusal;
  EXPECT_NE(refusal.find("hsBuildVisibility"), std::string::npos) << "names the call in progress: " << refusal;
  EXPECT_NE(refusal.find("hsContextSetInt"), std::string::npos) << "names the refused call: " << refusal;
  EXPECT_EQ(set_status, HS_ERROR_INVALID_OPERATION);
  EXPECT_NE(get_refusal.find("hsContextGetInt"), std::string::npos) << "getters are refused too: " << get_refusal;
  EXPECT_EQ(build_status, HS_ERROR_CANCELLED);
  EXPECT_EQ(vis, nullptr);
  // The refused set changed nothing.
  ASSERT_HS_OK(hsContextGetInt(ctx, "shadow_resolution", &value));
  EXPECT_EQ(value, kSlowResolution);
  // And the context is usable afterwards.
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  ASSERT_HS_OK(hsVisibilityRelease(vis));
  ASSERT_HS_OK(hsContextRelease(ctx));
}

// Release while another thread builds: the release returns at once, the build is cancelled and
// returns CANCELLED, the handle is dead for every later call, and (checked by ASan/TSan in
// `make sanitize` / `make tsan`) nothing touches freed memory.
TEST(Threading, ReleaseDuringABuildCancelsItAndFreesAfterIt) {
  HSContext ctx = scene_context(kSlowStrands, kSlowResolution);
  ASSERT_NE(ctx, nullptr) << last_message();
  std::atomic<bool> done{false};
  HSStatus build_status = HS_OK;
  std::string build_message;
  HSVisibility vis = nullptr;
  std::thread builder([&] {
    build_status = hsBuildVisibility(ctx, 0, "exact", &vis);
    if (build_status) build_message = last_message();
    done.store(true);
  });
  const std::string refusal = wait_until_busy([&] { return hsContextSetFloat(ctx, "kernel_width", 1.0f); }, done);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_HS_OK(hsContextRelease(ctx));
  const double release_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  // Dead at once, for every kind of call, while the build may still be unwinding.
  EXPECT_EQ(hsContextSetInt(ctx, "shadow_resolution", 64), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_message().find("not a live handle"), std::string::npos);
  EXPECT_EQ(hsContextCancel(ctx), HS_ERROR_INVALID_ARGUMENT);
  last_message();
  EXPECT_EQ(hsContextRelease(ctx), HS_ERROR_INVALID_ARGUMENT);
  last_message();
  builder.join();
  ASSERT_FALSE(refusal.empty()) << "the build finished before it was seen busy";
  EXPECT_EQ(build_status, HS_ERROR_CANCELLED) << build_message;
  EXPECT_EQ(vis, nullptr);
  // "Returns at once": it does not wait for the build. 1 s is far above a registry erase and far
  // below the build's seconds; it only guards against a release that waits for the build.
  EXPECT_LT(release_ms, 1000.0);
}

// The Blender worker-thread crash (docs/RELIABILITY.md): a worker thread creates a context and
// sets parameters while the UI thread releases it (the add-on's Context.__del__ on the main
// thread). Before the registry held references, hsContextSetInt checked the handle and then
// locked a mutex inside the freed context: a use-after-free (ASan: heap-use-after-free in
// hsContextSetInt). Now every call returns HS_OK or, once released, HS_ERROR_INVALID_ARGUMENT.
TEST(Threading, WorkerSetsParametersWhileAnotherThreadReleases) {
  for (int round = 0; round < 50; ++round) {
    HSContext ctx = nullptr;
    ASSERT_HS_OK(hsContextCreate("auto", &ctx));
    std::atomic<bool> started{false};
    std::atomic<int> ok{0}, refused{0}, other{0};
    std::thread worker([&] {
      for (int i = 0;; ++i) {
        const HSStatus s = (i & 1) ? hsContextSetInt(ctx, "shadow_resolution", 256 + i % 64)
                                   : hsContextSetFloat(ctx, "kernel_width", 1.0f);
        started.store(true);
        if (s == HS_OK) ++ok;
        else if (s == HS_ERROR_INVALID_ARGUMENT && last_message().find("not a live handle") != std::string::npos) {
          ++refused;
          return;
        } else {
          ++other;
          return;
        }
      }
    });
    while (!started.load()) std::this_thread::yield();
    ASSERT_HS_OK(hsContextRelease(ctx));
    worker.join();
    EXPECT_EQ(other.load(), 0) << "round " << round;
    EXPECT_EQ(refused.load(), 1) << "round " << round;
    EXPECT_GT(ok.load(), 0) << "round " << round;
  }
}

// Many threads on one context: each call either runs or is refused as busy; the state stays one
// a single call wrote (no torn settings), and the context stays usable.
TEST(Threading, ManyThreadsOnOneContextEitherRunOrAreRefused) {
  HSContext ctx = scene_context(64, 64);
  ASSERT_NE(ctx, nullptr) << last_message();
  std::atomic<int> ran{0}, busy{0}, wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 2000; ++i) {
        HSStatus s;
        if (i % 3 == 0) s = hsContextSetInt(ctx, "clusters", 1 + (t + i) % 8);
        else if (i % 3 == 1) {
          int64_t v = 0;
          s = hsContextGetInt(ctx, "clusters", &v);
          if (s == HS_OK && (v < 1 || v > 8)) ++wrong;
        } else {
          const HSLightDesc l = sun();
          s = i % 300 == 2 ? hsContextAddLight(ctx, &l, nullptr) : hsContextCancel(ctx);
        }
        if (s == HS_OK) ++ran;
        else if (s == HS_ERROR_INVALID_OPERATION && last_message().find("busy") != std::string::npos) ++busy;
        else ++wrong;
      }
    });
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_EQ(ran.load() + busy.load(), 4 * 2000);
  EXPECT_GT(ran.load(), 0);
  HSVisibility vis = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  ASSERT_HS_OK(hsVisibilityRelease(vis));
  ASSERT_HS_OK(hsContextRelease(ctx));
}

// Different contexts are independent: four threads build and evaluate the same scene at once and
// get exactly what one thread gets alone (the CPU backend is deterministic for any thread count).
TEST(Threading, DifferentContextsRunConcurrentlyWithIdenticalResults) {
  const Hair h(400);
  std::vector<float> points;
  for (int i = 0; i < 256; ++i) points.insert(points.end(), {0.01f * float(i % 16) - 0.08f, 0.01f * float(i / 16) - 0.08f, -0.7f});
  const HSBuffer pts = buffer(points.data(), points.size() / 3, HS_FORMAT_FLOAT3);
  const auto run = [&](std::vector<float>& out) -> HSStatus {
    HSContext ctx = scene_context(400, 128);
    if (!ctx) return HS_ERROR_INTERNAL;
    HSVisibility vis = nullptr;
    HSStatus s = hsBuildVisibility(ctx, 0, "dc", &vis);
    out.assign(points.size() / 3, -1.0f);
    if (s == HS_OK) s = hsVisibilityEvaluate(vis, &pts, out.data(), 1);
    hsVisibilityRelease(vis);
    hsContextRelease(ctx);
    return s;
  };
  std::vector<float> alone;
  ASSERT_HS_OK(run(alone));
  std::array<std::vector<float>, 4> each;
  std::array<HSStatus, 4> status{};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) threads.emplace_back([&, t] { status[size_t(t)] = run(each[size_t(t)]); });
  for (std::thread& th : threads) th.join();
  bool shadowed = false;
  for (float v : alone) shadowed = shadowed || v < 0.99f;
  EXPECT_TRUE(shadowed) << "the probe points lie behind the ball";
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(status[size_t(t)], HS_OK);
    EXPECT_EQ(each[size_t(t)], alone) << "thread " << t;  // bit-identical
  }
}

// Readers of one visibility map run concurrently; releasing it while they read is safe: each
// read either completes or is refused as released.
TEST(Threading, EvaluateOnManyThreadsWhileTheMapIsReleased) {
  HSContext ctx = scene_context(400, 256);
  ASSERT_NE(ctx, nullptr) << last_message();
  HSVisibility vis = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  ASSERT_HS_OK(hsContextRelease(ctx));  // maps outlive their context
  std::vector<float> points(3 * 4096, 0.0f);
  for (size_t i = 0; i < points.size(); i += 3) points[i + 2] = -0.7f;
  const HSBuffer pts = buffer(points.data(), points.size() / 3, HS_FORMAT_FLOAT3);
  std::atomic<int> ok{0}, refused{0}, wrong{0};
  std::atomic<bool> go{false};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      std::vector<float> out(points.size() / 3);
      while (!go.load()) std::this_thread::yield();
      for (int i = 0; i < 200; ++i) {
        const HSStatus s = hsVisibilityEvaluate(vis, &pts, out.data(), 1);
        if (s == HS_OK) ++ok;
        else if (s == HS_ERROR_INVALID_ARGUMENT && last_message().find("not a live handle") != std::string::npos) {
          ++refused;
          return;
        } else {
          ++wrong;
          return;
        }
      }
    });
  go.store(true);
  while (ok.load() < 4) std::this_thread::yield();
  ASSERT_HS_OK(hsVisibilityRelease(vis));
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GE(ok.load(), 4);
}

// A handle of one kind passed as another is refused, not reinterpreted (a crash before).
TEST(Threading, HandlesAreTyped) {
  HSContext ctx = scene_context(64, 64);
  ASSERT_NE(ctx, nullptr) << last_message();
  HSVisibility vis = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  HSContext as_context = reinterpret_cast<HSContext>(vis);
  EXPECT_EQ(hsContextSetInt(as_context, "clusters", 2), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_message().find("is a handle of kind 'visibility', not 'context'"), std::string::npos);
  EXPECT_EQ(hsContextRelease(as_context), HS_ERROR_INVALID_ARGUMENT);
  last_message();
  EXPECT_EQ(hsImageRelease(reinterpret_cast<HSImage>(ctx)), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(last_message().find("is a handle of kind 'context', not 'image'"), std::string::npos);
  HSStats stats;
  EXPECT_EQ(hsVisibilityGetStats(reinterpret_cast<HSVisibility>(ctx), &stats), HS_ERROR_INVALID_ARGUMENT);
  last_message();
  ASSERT_HS_OK(hsVisibilityRelease(vis));
  ASSERT_HS_OK(hsContextRelease(ctx));
}

}  // namespace
