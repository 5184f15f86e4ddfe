// The C API through its public header only: every error path returns its status with a message
// (and never crashes), plus one complete happy path and cancellation from another thread.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "hairshadow.h"

namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Checks that the last call failed with `want`, that hsGetLastError() reports it with a message
// containing `needle` (or one of its '|'-separated alternatives), and that reading the error
// reset it to HS_OK.
void expect_error(HSStatus got, HSStatus want, const std::string& needle, const char* what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(got, want);
  const char* message = nullptr;
  EXPECT_EQ(hsGetLastError(&message), want);
  ASSERT_NE(message, nullptr);
  EXPECT_GT(std::strlen(message), 0u);
  bool found = false;
  for (size_t start = 0;;) {
    const size_t bar = needle.find('|', start);
    found = found || std::string(message).find(needle.substr(start, bar - start)) != std::string::npos;
    if (bar == std::string::npos) break;
    start = bar + 1;
  }
  EXPECT_TRUE(found) << "message \"" << message << "\" does not name \"" << needle << "\"";
  EXPECT_EQ(hsGetLastError(nullptr), HS_OK) << "reading the error resets it";
}
#define EXPECT_HS_ERROR(call, status, needle) expect_error((call), (status), (needle), #call)
#define ASSERT_HS_OK(call)                                                             \
  do {                                                                                 \
    const HSStatus hs_status_ = (call);                                                \
    const char* hs_message_ = nullptr;                                                 \
    if (hs_status_ != HS_OK) hsGetLastError(&hs_message_);                             \
    ASSERT_EQ(hs_status_, HS_OK) << #call << ": " << (hs_message_ ? hs_message_ : ""); \
  } while (0)

// Stores an integer in a C enum field the way C code can, including values outside the C++
// enumeration's range (which no C++ expression may produce).
template <class Enum>
void set_raw(Enum& field, int32_t value) {
  static_assert(sizeof(Enum) == sizeof(int32_t), "C enums are int-sized on the supported ABIs");
  std::memcpy(&field, &value, sizeof value);
}

HSBuffer buffer(const void* data, size_t count, HSFormat format, size_t stride = 0) {
  HSBuffer b;
  std::memset(&b, 0, sizeof b);
  b.data = data;
  b.count = count;
  b.format = format;
  b.stride = stride;
  return b;
}

// Hair as a caller holds it: xyz triples and offsets.
struct Hair {
  std::vector<float> xyz;
  std::vector<uint32_t> offsets{0};
  void strand(const std::vector<std::array<float, 3>>& pts) {
    for (const auto& p : pts) xyz.insert(xyz.end(), p.begin(), p.end());
    offsets.push_back(uint32_t(xyz.size() / 3));
  }
  size_t points() const { return xyz.size() / 3; }
  size_t strands() const { return offsets.size() - 1; }
  HSHairDesc desc() const {
    HSHairDesc d;
    std::memset(&d, 0, sizeof d);  // zero transform = identity, zero material = defaults
    d.points = buffer(xyz.data(), points(), HS_FORMAT_FLOAT3);
    d.strand_offsets = buffer(offsets.data(), offsets.size(), HS_FORMAT_UINT32);
    d.default_radius = 0.004f;
    d.default_opacity = 0.6f;
    return d;
  }
};

// A sheet of n strands along x in the plane z = 0, spanning [-0.5, 0.5]^2.
Hair sheet(int n = 32, int points = 5) {
  Hair h;
  for (int s = 0; s < n; ++s) {
    std::vector<std::array<float, 3>> pts;
    for (int i = 0; i < points; ++i)
      pts.push_back({-0.5f + float(i) / float(points - 1), -0.5f + float(s) / float(n - 1), 0.0f});
    h.strand(pts);
  }
  return h;
}

// n strands from just inside a unit ball outwards, all around the origin.
Hair ball(int n) {
  Hair h;
  for (int s = 0; s < n; ++s) {
    const float u = (float(s) + 0.5f) / float(n), z = 1.0f - 2.0f * u, r = std::sqrt(1.0f - z * z);
    const float a = 2.399963f * float(s);  // golden angle: evenly over the sphere
    const float d[3] = {r * std::cos(a), r * std::sin(a), z};
    std::vector<std::array<float, 3>> pts;
    for (int i = 0; i < 4; ++i) {
      const float t = 0.6f + 0.1f * float(i);
      pts.push_back({t * d[0], t * d[1], t * d[2]});
    }
    h.strand(pts);
  }
  return h;
}

HSLightDesc sun_desc() {
  HSLightDesc l;
  std::memset(&l, 0, sizeof l);
  l.type = HS_LIGHT_SUN;
  l.direction[2] = -1.0f;
  l.color[0] = l.color[1] = l.color[2] = 1.0f;
  l.power = 3.0f;
  return l;
}

HSLightDesc point_desc(float x, float y, float z) {
  HSLightDesc l = sun_desc();
  l.type = HS_LIGHT_POINT;
  l.position[0] = x, l.position[1] = y, l.position[2] = z;
  l.power = 100.0f;
  return l;
}

// A context owned by the test (released at scope exit).
struct Context {
  HSContext ctx = nullptr;
  Context() {
    EXPECT_EQ(hsContextCreate("cpu", &ctx), HS_OK);
    EXPECT_EQ(hsContextSetInt(ctx, "shadow_resolution", 64), HS_OK);
  }
  ~Context() { hsContextRelease(ctx); }
  operator HSContext() const { return ctx; }
};

// ---------------------------------------------------------------------------------------------
TEST(CApi, VersionAndStructSizes) {
  EXPECT_EQ(hsGetVersion(), uint32_t(HS_VERSION));
  EXPECT_EQ(hsGetVersion(), uint32_t(HS_VERSION_MAJOR * 10000 + HS_VERSION_MINOR * 100 + HS_VERSION_PATCH));
  const std::string expected = std::to_string(HS_VERSION_MAJOR) + "." + std::to_string(HS_VERSION_MINOR) +
                               "." + std::to_string(HS_VERSION_PATCH);
  ASSERT_NE(hsGetVersionString(), nullptr);
  EXPECT_EQ(std::string(hsGetVersionString()), expected);

  EXPECT_EQ(hsGetStructSize(HS_STRUCT_BUFFER), sizeof(HSBuffer));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_HAIR_DESC), sizeof(HSHairDesc));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_MESH_DESC), sizeof(HSMeshDesc));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_LIGHT_DESC), sizeof(HSLightDesc));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_STATS), sizeof(HSStats));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_CAMERA_DESC), sizeof(HSCameraDesc));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_RENDER_DESC), sizeof(HSRenderDesc));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_RENDER_STATS), sizeof(HSRenderStats));
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_PARAMETER_INFO), sizeof(HSParameterInfo));
  // (An unknown type cannot be passed from C++ without undefined behaviour: the enumerators fill
  // HSStructType's whole value range 0..15. C callers can; the library answers 0.)
}

TEST(CApi, LastErrorIsPerThreadAndResetsOnRead) {
  EXPECT_EQ(hsGetLastError(nullptr), HS_OK);  // nothing failed yet on this thread
  HSContext ctx = nullptr;
  EXPECT_EQ(hsContextCreate("metal", &ctx), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(ctx, nullptr);
  // Another thread sees its own (empty) error state.
  HSStatus other = HS_ERROR_INTERNAL;
  std::thread([&] { other = hsGetLastError(nullptr); }).join();
  EXPECT_EQ(other, HS_OK);
  // A later success does not clear it: it holds the most recent failure until read.
  ASSERT_EQ(hsContextCreate("cpu", &ctx), HS_OK);
  const char* message = nullptr;
  EXPECT_EQ(hsGetLastError(&message), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(message).find("metal"), std::string::npos) << message;
  EXPECT_EQ(hsGetLastError(&message), HS_OK);
  EXPECT_EQ(hsContextRelease(ctx), HS_OK);
}

// ---------------------------------------------------------------------------------------------
TEST(CApi, Backends) {
  HSContext ctx = nullptr;
  EXPECT_HS_ERROR(hsContextCreate("metal", &ctx), HS_ERROR_INVALID_ARGUMENT, "unknown backend");
  EXPECT_EQ(ctx, nullptr);
  EXPECT_HS_ERROR(hsContextCreate("", &ctx), HS_ERROR_INVALID_ARGUMENT, "unknown backend");
  EXPECT_HS_ERROR(hsContextCreate("cpu", nullptr), HS_ERROR_INVALID_ARGUMENT, "out_context");
#if HS_HAVE_VULKAN
  // Built with the Vulkan backend: "vulkan" is a Vulkan context where the loader finds a device
  // (a software one counts when asked for by name), and HS_ERROR_UNSUPPORTED naming Vulkan where
  // there is none. Nothing else.
  const HSStatus vk = hsContextCreate("vulkan", &ctx);
  if (vk == HS_OK) {
    const char* backend = nullptr;
    ASSERT_HS_OK(hsContextGetBackend(ctx, &backend));
    EXPECT_STREQ(backend, "vulkan");
    ASSERT_HS_OK(hsContextRelease(ctx));
  } else {
    EXPECT_HS_ERROR(vk, HS_ERROR_UNSUPPORTED, "Vulkan|vulkan");
    EXPECT_EQ(ctx, nullptr);
  }
#else
  // Built without it: refused as unsupported, not unknown.
  EXPECT_HS_ERROR(hsContextCreate("vulkan", &ctx), HS_ERROR_UNSUPPORTED, "Vulkan");
  EXPECT_EQ(ctx, nullptr);
#endif
  for (const char* name : {"cpu", "auto", static_cast<const char*>(nullptr)}) {
    SCOPED_TRACE(name ? name : "NULL");
    ASSERT_HS_OK(hsContextCreate(name, &ctx));
    const char* backend = nullptr;
    ASSERT_HS_OK(hsContextGetBackend(ctx, &backend));
    ASSERT_NE(backend, nullptr);
    if (name && std::string(name) == "cpu") {
      EXPECT_STREQ(backend, "cpu");
    } else {  // "auto" and NULL pick the best available: the CPU unless a Vulkan GPU is present
#if HS_HAVE_VULKAN
      EXPECT_TRUE(std::string(backend) == "cpu" || std::string(backend) == "vulkan") << backend;
#else
      EXPECT_STREQ(backend, "cpu");
#endif
    }
    EXPECT_HS_ERROR(hsContextGetBackend(ctx, nullptr), HS_ERROR_INVALID_ARGUMENT, "out_name");
    ASSERT_HS_OK(hsContextRelease(ctx));
  }
}

TEST(CApi, HandlesNullUnknownAndReleased) {
  // NULL handles.
  EXPECT_HS_ERROR(hsContextSetInt(nullptr, "clusters", 4), HS_ERROR_INVALID_ARGUMENT, "NULL");
  EXPECT_HS_ERROR(hsContextAddHair(nullptr, nullptr, nullptr), HS_ERROR_INVALID_ARGUMENT, "NULL");
  EXPECT_HS_ERROR(hsContextCancel(nullptr), HS_ERROR_INVALID_ARGUMENT, "NULL");
  HSVisibility vis = nullptr;
  EXPECT_HS_ERROR(hsBuildVisibility(nullptr, 0, "dc", &vis), HS_ERROR_INVALID_ARGUMENT, "NULL");
  EXPECT_HS_ERROR(hsVisibilityEvaluate(nullptr, nullptr, nullptr, 0), HS_ERROR_INVALID_ARGUMENT, "NULL");
  HSStats stats;
  EXPECT_HS_ERROR(hsVisibilityGetStats(nullptr, &stats), HS_ERROR_INVALID_ARGUMENT, "NULL");
  // Releasing NULL is a no-op.
  EXPECT_EQ(hsContextRelease(nullptr), HS_OK);
  EXPECT_EQ(hsVisibilityRelease(nullptr), HS_OK);
  EXPECT_EQ(hsGetLastError(nullptr), HS_OK);

  // A pointer that was never a handle is refused without being dereferenced.
  int not_a_handle = 42;
  HSContext fake = reinterpret_cast<HSContext>(&not_a_handle);
  EXPECT_HS_ERROR(hsContextSetInt(fake, "clusters", 4), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  EXPECT_HS_ERROR(hsContextRelease(fake), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  EXPECT_HS_ERROR(hsVisibilityRelease(reinterpret_cast<HSVisibility>(&not_a_handle)),
                  HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  EXPECT_EQ(not_a_handle, 42);

  // Released handles (no new handle is created in between, so the address cannot be reused).
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 32));
  const Hair h = sheet(8, 3);
  const HSHairDesc desc = h.desc();
  const HSLightDesc light = sun_desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &desc, nullptr));
  ASSERT_HS_OK(hsContextAddLight(ctx, &light, nullptr));
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  ASSERT_HS_OK(hsContextRelease(ctx));
  EXPECT_HS_ERROR(hsContextRelease(ctx), HS_ERROR_INVALID_ARGUMENT, "released");  // double release
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "clusters", 4), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  HSVisibility none = nullptr;
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", &none), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  EXPECT_EQ(none, nullptr);
  // The visibility map outlives its context.
  const float p[3] = {0.0f, 0.0f, -0.5f};
  const HSBuffer where = buffer(p, 1, HS_FORMAT_FLOAT3);
  float v = -1.0f;
  ASSERT_HS_OK(hsVisibilityEvaluate(vis, &where, &v, 0));
  EXPECT_GT(v, 0.0f);
  EXPECT_LT(v, 1.0f);
  ASSERT_HS_OK(hsVisibilityRelease(vis));
  EXPECT_HS_ERROR(hsVisibilityRelease(vis), HS_ERROR_INVALID_ARGUMENT, "released");
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, &where, &v, 0), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
  EXPECT_HS_ERROR(hsVisibilityGetStats(vis, &stats), HS_ERROR_INVALID_ARGUMENT, "not a live handle");
}

// ---------------------------------------------------------------------------------------------
TEST(CApi, Parameters) {
  Context ctx;
  int64_t i = 0;
  float f = 0.0f;
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 256));
  ASSERT_HS_OK(hsContextGetInt(ctx, "shadow_resolution", &i));
  EXPECT_EQ(i, 256);
  ASSERT_HS_OK(hsContextSetFloat(ctx, "kernel_width", 1.5f));
  ASSERT_HS_OK(hsContextGetFloat(ctx, "kernel_width", &f));
  EXPECT_EQ(f, 1.5f);

  EXPECT_HS_ERROR(hsContextSetInt(ctx, "no_such_parameter", 1), HS_ERROR_INVALID_ARGUMENT,
                  "unknown parameter");
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "no_such_parameter", 1.0f), HS_ERROR_INVALID_ARGUMENT,
                  "unknown parameter");
  EXPECT_HS_ERROR(hsContextGetInt(ctx, "no_such_parameter", &i), HS_ERROR_INVALID_ARGUMENT,
                  "unknown parameter");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, nullptr, 1), HS_ERROR_INVALID_ARGUMENT, "name");
  EXPECT_HS_ERROR(hsContextGetInt(ctx, "clusters", nullptr), HS_ERROR_INVALID_ARGUMENT, "out_value");
  EXPECT_HS_ERROR(hsContextGetFloat(ctx, "kernel_width", nullptr), HS_ERROR_INVALID_ARGUMENT, "out_value");

  // Out of range: refused, naming the parameter, and the value is left unchanged.
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "shadow_resolution", 0), HS_ERROR_INVALID_ARGUMENT,
                  "shadow_resolution");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "shadow_resolution", 65536), HS_ERROR_INVALID_ARGUMENT,
                  "shadow_resolution");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "shadow_resolution", -1), HS_ERROR_INVALID_ARGUMENT,
                  "shadow_resolution");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "shadow_resolution", int64_t(1) << 40), HS_ERROR_INVALID_ARGUMENT,
                  "shadow_resolution");
  ASSERT_HS_OK(hsContextGetInt(ctx, "shadow_resolution", &i));
  EXPECT_EQ(i, 256);
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "clusters", 9), HS_ERROR_INVALID_ARGUMENT, "clusters");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "clusters", 0), HS_ERROR_INVALID_ARGUMENT, "clusters");
  ASSERT_HS_OK(hsContextGetInt(ctx, "clusters", &i));
  EXPECT_EQ(i, 4);
  ASSERT_HS_OK(hsContextSetInt(ctx, "clusters", 8));  // K = 8 is in range
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "kernel_width", 0.0f), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "kernel_width", kNan), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "kernel_width", kInf), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "kernel_width", -1.0f), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
  ASSERT_HS_OK(hsContextGetFloat(ctx, "kernel_width", &f));
  EXPECT_EQ(f, 1.5f);
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "memory_limit_mb", 15), HS_ERROR_INVALID_ARGUMENT, "memory_limit_mb");
  EXPECT_HS_ERROR(hsContextSetInt(ctx, "threads", -1), HS_ERROR_INVALID_ARGUMENT, "threads");
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "receiver_bias", 1.0f), HS_ERROR_INVALID_ARGUMENT, "receiver_bias");
  // An integer parameter refuses a fractional value; a float parameter has no integer getter.
  EXPECT_HS_ERROR(hsContextSetFloat(ctx, "clusters", 2.5f), HS_ERROR_INVALID_ARGUMENT, "clusters");
  EXPECT_HS_ERROR(hsContextGetInt(ctx, "kernel_width", &i), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
}

// ---------------------------------------------------------------------------------------------
TEST(CApi, HairRefusedWithReasons) {
  Context ctx;
  const Hair good = sheet(4, 4);  // 16 points, 4 strands
  uint32_t id = 99;
  EXPECT_HS_ERROR(hsContextAddHair(ctx, nullptr, &id), HS_ERROR_INVALID_ARGUMENT, "desc");

  // Non-finite coordinates, named by point.
  for (float bad : {kNan, kInf, -kInf}) {
    Hair h = good;
    h.xyz[3 * 5 + 1] = bad;
    const HSHairDesc d = h.desc();
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "point 5");
  }
  // Offsets: not starting at 0, decreasing, last != point count, missing.
  for (const std::vector<uint32_t>& offsets :
       {std::vector<uint32_t>{1, 4, 8, 12, 16}, std::vector<uint32_t>{0, 8, 4, 12, 16},
        std::vector<uint32_t>{0, 4, 8, 12, 15}, std::vector<uint32_t>{0, 4, 8, 12, 17}}) {
    Hair h = good;
    h.offsets = offsets;
    const HSHairDesc d = h.desc();
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "strand_offsets");
  }
  {
    HSHairDesc d = good.desc();
    d.strand_offsets = buffer(nullptr, 0, HS_FORMAT_UINT32);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "strand_offsets");
    const int32_t negative[5] = {0, 4, -8, 12, 16};
    d.strand_offsets = buffer(negative, 5, HS_FORMAT_INT32);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "negative");
    d.strand_offsets = buffer(good.offsets.data(), good.offsets.size(), HS_FORMAT_FLOAT);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "UINT32 or INT32");
  }
  // Buffers: NULL data with a count, unknown or wrong format, stride below one element, absurd count.
  {
    HSHairDesc d = good.desc();
    d.points = buffer(nullptr, 16, HS_FORMAT_FLOAT3);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "NULL");
    d.points = buffer(good.xyz.data(), 16, HSFormat(5));  // in HSFormat's range, not a format
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "unknown format");
    set_raw(d.points.format, 99);  // what a C caller can store, beyond the C++ enum's range
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "unknown format");
    d.points = buffer(good.xyz.data(), 16, HS_FORMAT_UNDEFINED);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "format");
    d.points = buffer(good.xyz.data(), 16, HS_FORMAT_FLOAT2);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "FLOAT3 or FLOAT4");
    d.points = buffer(good.xyz.data(), 16, HS_FORMAT_FLOAT3, 8);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "stride");
    d.points = buffer(good.xyz.data(), 16, HS_FORMAT_FLOAT4, 12);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "stride");
    d.points = buffer(good.xyz.data(), size_t(1) << 40, HS_FORMAT_FLOAT3);  // refused before any read
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "absurd");
    d.points = buffer(good.xyz.data(), SIZE_MAX, HS_FORMAT_FLOAT3);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "absurd");
  }
  // Per-point values out of range; transform not finite.
  {
    std::vector<float> radius(16, 0.01f), opacity(16, 0.5f);
    HSHairDesc d = good.desc();
    radius[7] = -0.01f;
    d.radius = buffer(radius.data(), 16, HS_FORMAT_FLOAT);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "point 7");
    radius[7] = kNan;
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "point 7");
    d.radius = buffer(radius.data(), 15, HS_FORMAT_FLOAT);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "radius");
    d = good.desc();
    opacity[3] = 1.5f;
    d.opacity = buffer(opacity.data(), 16, HS_FORMAT_FLOAT);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "point 3");
    d = good.desc();
    d.default_opacity = 2.0f;
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "opacity");
    d = good.desc();
    d.transform[0] = 1.0f, d.transform[5] = 1.0f, d.transform[10] = 1.0f, d.transform[15] = kNan;
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "transform");
  }
  EXPECT_EQ(id, 99u) << "a refused hair object gets no id";

  // Opacity and colour per point or per strand are accepted; any other count is refused.
  {
    std::vector<float> per_point(16, 0.5f), per_strand(4, 0.7f), wrong(5, 0.5f);
    std::vector<float> rgb_point(48, 0.3f), rgb_strand(12, 0.2f), rgb_wrong(15, 0.1f);
    HSHairDesc d = good.desc();
    d.opacity = buffer(per_point.data(), 16, HS_FORMAT_FLOAT);
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, &id));
    EXPECT_EQ(id, 0u);
    d.opacity = buffer(per_strand.data(), 4, HS_FORMAT_FLOAT);
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, &id));
    EXPECT_EQ(id, 1u);
    d.opacity = buffer(wrong.data(), 5, HS_FORMAT_FLOAT);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "per point or per strand");
    d.opacity = buffer(per_point.data(), 16, HS_FORMAT_UINT32);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "FLOAT");
    d = good.desc();
    d.color = buffer(rgb_point.data(), 16, HS_FORMAT_FLOAT3);
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, &id));
    d.color = buffer(rgb_strand.data(), 4, HS_FORMAT_FLOAT3);
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, &id));
    d.color = buffer(rgb_wrong.data(), 5, HS_FORMAT_FLOAT3);
    EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, &id), HS_ERROR_INVALID_ARGUMENT, "per point or per strand");
    EXPECT_EQ(id, 3u);
  }
}

TEST(CApi, DegenerateStrands) {
  // Strands with 0 or 1 point and zero-length segments are accepted beside real ones...
  Hair h = sheet(8, 3);
  h.strand({});
  h.strand({{0.2f, 0.2f, 0.1f}});
  h.strand({{0.1f, 0.1f, 0.1f}, {0.1f, 0.1f, 0.1f}});
  {
    Context ctx;
    const HSHairDesc d = h.desc();
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
    const HSLightDesc light = sun_desc();
    ASSERT_HS_OK(hsContextAddLight(ctx, &light, nullptr));
    HSVisibility vis = nullptr;
    ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
    ASSERT_HS_OK(hsVisibilityRelease(vis));
  }
  // ...but a scene of nothing else casts nothing, and the build says so.
  Hair only_empty;
  only_empty.strand({});
  only_empty.strand({{0.2f, 0.2f, 0.1f}});
  Hair only_zero_length;
  only_zero_length.strand({{0.1f, 0.1f, 0.1f}, {0.1f, 0.1f, 0.1f}});
  only_zero_length.strand({{0.3f, 0.1f, 0.1f}, {0.3f, 0.1f, 0.1f}, {0.3f, 0.1f, 0.1f}});
  for (const Hair* hair : {&only_empty, &only_zero_length}) {
    Context ctx;
    const HSHairDesc d = hair->desc();
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
    const HSLightDesc light = sun_desc();
    ASSERT_HS_OK(hsContextAddLight(ctx, &light, nullptr));
    HSVisibility vis = nullptr;
    EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", &vis), HS_ERROR_INVALID_ARGUMENT, "no hair segments");
    EXPECT_EQ(vis, nullptr);
  }
}

// ---------------------------------------------------------------------------------------------
TEST(CApi, LightsAndBuildErrors) {
  Context ctx;
  HSVisibility vis = nullptr;
  // Light index not added (no lights yet, then one past the end).
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", &vis), HS_ERROR_INVALID_OPERATION, "light index 0");
  EXPECT_EQ(vis, nullptr) << "no handle comes back from a failed build";
  const HSLightDesc sun = sun_desc();
  uint32_t index = 99;
  ASSERT_HS_OK(hsContextAddLight(ctx, &sun, &index));
  EXPECT_EQ(index, 0u);
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 1, "dc", &vis), HS_ERROR_INVALID_OPERATION, "light index 1");
  // Empty scene: a light but no hair.
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", &vis), HS_ERROR_INVALID_ARGUMENT, "empty");
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", nullptr), HS_ERROR_INVALID_ARGUMENT, "out_visibility");
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, nullptr, &vis), HS_ERROR_INVALID_ARGUMENT, "method");
  // Unknown method, with the valid names listed.
  const Hair h = sheet();
  const HSHairDesc d = h.desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "deep", &vis), HS_ERROR_INVALID_ARGUMENT, "dc-fused");
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "", &vis), HS_ERROR_INVALID_ARGUMENT, "unknown shadow method");
  for (const char* m : {"dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth"}) {
    ASSERT_HS_OK(hsBuildVisibility(ctx, 0, m, &vis));
    ASSERT_HS_OK(hsVisibilityRelease(vis));
  }

  // Bad lights are refused when added.
  HSLightDesc l = sun_desc();
  set_raw(l.type, 7);  // a C caller's out-of-range enum value
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "light type");
  l = sun_desc();
  l.direction[2] = 0.0f;
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "direction");
  l = point_desc(kNan, 0.0f, 3.0f);
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "non-finite");
  l = sun_desc();
  l.power = kInf;
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "non-finite");
  l = sun_desc();
  l.shadow_resolution = 4;
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "shadow_resolution");
  l.shadow_resolution = 65536;
  EXPECT_HS_ERROR(hsContextAddLight(ctx, &l, &index), HS_ERROR_INVALID_ARGUMENT, "shadow_resolution");
  EXPECT_HS_ERROR(hsContextAddLight(ctx, nullptr, &index), HS_ERROR_INVALID_ARGUMENT, "desc");
  EXPECT_EQ(index, 0u);
}

TEST(CApi, LightInsideTheHairIsRefused) {
  Context ctx;
  const Hair h = ball(200);
  const HSHairDesc d = h.desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  const HSLightDesc centre = point_desc(0.0f, 0.0f, 0.0f), inside = point_desc(0.2f, -0.1f, 0.05f),
                    outside = point_desc(0.0f, 0.0f, 5.0f);
  uint32_t i_centre = 0, i_inside = 0, i_outside = 0;
  ASSERT_HS_OK(hsContextAddLight(ctx, &centre, &i_centre));
  ASSERT_HS_OK(hsContextAddLight(ctx, &inside, &i_inside));
  ASSERT_HS_OK(hsContextAddLight(ctx, &outside, &i_outside));
  HSVisibility vis = nullptr;
  // At the centre the view has no axis; off-centre, casters lie beside and behind the light.
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, i_centre, "dc", &vis), HS_ERROR_INVALID_ARGUMENT,
                  "inside|centre of the hair");
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, i_inside, "dc", &vis), HS_ERROR_INVALID_ARGUMENT, "inside");
  EXPECT_EQ(vis, nullptr);
  ASSERT_HS_OK(hsBuildVisibility(ctx, i_outside, "dc", &vis));  // the same hair, lit from outside
  ASSERT_HS_OK(hsVisibilityRelease(vis));
}

TEST(CApi, MemoryLimit) {
  Context ctx;
  const Hair h = sheet();
  const HSHairDesc d = h.desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  const HSLightDesc sun = sun_desc();
  ASSERT_HS_OK(hsContextAddLight(ctx, &sun, nullptr));
  ASSERT_HS_OK(hsContextSetInt(ctx, "memory_limit_mb", 16));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 8192));  // dc needs ~100 bytes a texel: 6 GiB
  HSVisibility vis = nullptr;
  for (const char* m : {"dc", "exact", "osm"}) {
    EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, m, &vis), HS_ERROR_OUT_OF_MEMORY, "memory_limit_mb");
    EXPECT_EQ(vis, nullptr);
  }
  // Within the limit the same scene builds.
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  ASSERT_HS_OK(hsVisibilityRelease(vis));
}

TEST(CApi, MeshRefusedWithReasons) {
  Context ctx;
  const float pos[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, kNan, 0, 0};
  const uint32_t tri[3] = {0, 1, 2}, bad_index[3] = {0, 1, 7}, two[2] = {0, 1};
  HSMeshDesc m;
  std::memset(&m, 0, sizeof m);
  m.positions = buffer(pos, 3, HS_FORMAT_FLOAT3);
  m.indices = buffer(tri, 3, HS_FORMAT_UINT32);
  uint32_t id = 99;
  ASSERT_HS_OK(hsContextAddMesh(ctx, &m, &id));
  EXPECT_EQ(id, 0u);
  m.indices = buffer(bad_index, 3, HS_FORMAT_UINT32);
  EXPECT_HS_ERROR(hsContextAddMesh(ctx, &m, &id), HS_ERROR_INVALID_ARGUMENT, "past the vertex count");
  m.indices = buffer(two, 2, HS_FORMAT_UINT32);
  EXPECT_HS_ERROR(hsContextAddMesh(ctx, &m, &id), HS_ERROR_INVALID_ARGUMENT, "multiple of 3");
  m.indices = buffer(tri, 3, HS_FORMAT_UINT32);
  m.positions = buffer(pos, 4, HS_FORMAT_FLOAT3);
  EXPECT_HS_ERROR(hsContextAddMesh(ctx, &m, &id), HS_ERROR_INVALID_ARGUMENT, "vertex 3");
  EXPECT_HS_ERROR(hsContextAddMesh(ctx, nullptr, &id), HS_ERROR_INVALID_ARGUMENT, "desc");
  EXPECT_EQ(id, 0u);
}

// ---------------------------------------------------------------------------------------------
TEST(CApi, EvaluateErrors) {
  Context ctx;
  const Hair h = sheet();
  const HSHairDesc d = h.desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  const HSLightDesc sun = sun_desc();
  ASSERT_HS_OK(hsContextAddLight(ctx, &sun, nullptr));
  HSVisibility vis = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "dc", &vis));
  const float p[6] = {0.0f, 0.0f, -0.5f, 0.0f, kNan, -0.5f};
  float out[2] = {-1.0f, -1.0f};
  HSBuffer b = buffer(p, 2, HS_FORMAT_FLOAT3);
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, &b, out, 0), HS_ERROR_INVALID_ARGUMENT, "point 1");
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, nullptr, out, 0), HS_ERROR_INVALID_ARGUMENT, "points");
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, &b, nullptr, 0), HS_ERROR_INVALID_ARGUMENT, "out");
  b = buffer(p, 2, HS_FORMAT_FLOAT);
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, &b, out, 0), HS_ERROR_INVALID_ARGUMENT, "FLOAT3 or FLOAT4");
  b = buffer(nullptr, 2, HS_FORMAT_FLOAT3);
  EXPECT_HS_ERROR(hsVisibilityEvaluate(vis, &b, out, 0), HS_ERROR_INVALID_ARGUMENT, "NULL");
  EXPECT_EQ(out[0], -1.0f) << "nothing is written on failure";
  b = buffer(nullptr, 0, HS_FORMAT_FLOAT3);
  EXPECT_EQ(hsVisibilityEvaluate(vis, &b, nullptr, 0), HS_OK);  // nothing to evaluate
  EXPECT_HS_ERROR(hsVisibilityGetStats(vis, nullptr), HS_ERROR_INVALID_ARGUMENT, "out_stats");
  ASSERT_HS_OK(hsVisibilityRelease(vis));
}

// ---------------------------------------------------------------------------------------------
// The whole lifecycle, with hair handed over as a NumPy float32 array of shape (N, 4) sliced every
// other row (arr[::2]: FLOAT4, stride 32 bytes) and receivers as arr[:, :3] of an (M, 4) array
// (FLOAT3, stride 16), results written to every other float.
TEST(CApi, HappyPath) {
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 128));
  const int strands = 48, per = 6;
  std::vector<float> array(size_t(strands) * per * 2 * 4, 1e30f);  // odd rows are junk, never read
  std::vector<uint32_t> offsets;
  for (int s = 0; s < strands; ++s) {
    offsets.push_back(uint32_t(s * per));
    for (int i = 0; i < per; ++i) {
      float* row = &array[size_t(2 * (s * per + i)) * 4];
      row[0] = -0.5f + float(i) / float(per - 1), row[1] = -0.5f + float(s) / float(strands - 1),
      row[2] = 0.0f;
      row[3] = 1.0f;  // w, ignored
    }
  }
  offsets.push_back(uint32_t(strands * per));
  HSHairDesc hair;
  std::memset(&hair, 0, sizeof hair);
  hair.points = buffer(array.data(), size_t(strands) * per, HS_FORMAT_FLOAT4, 32);
  hair.strand_offsets = buffer(offsets.data(), offsets.size(), HS_FORMAT_UINT32);
  hair.default_radius = 0.004f;
  hair.default_opacity = 0.7f;
  uint32_t hair_id = 99, light_index = 99;
  ASSERT_HS_OK(hsContextAddHair(ctx, &hair, &hair_id));
  EXPECT_EQ(hair_id, 0u);
  const HSLightDesc sun = sun_desc();
  ASSERT_HS_OK(hsContextAddLight(ctx, &sun, &light_index));
  EXPECT_EQ(light_index, 0u);
  HSVisibility dc = nullptr, exact = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, light_index, "dc", &dc));
  ASSERT_HS_OK(hsBuildVisibility(ctx, light_index, "exact", &exact));
  ASSERT_NE(dc, nullptr);

  // Receivers: 3 above the sheet, 3 below it, 1 far off the map.
  const float rx[7][4] = {{0.1f, 0.05f, 0.3f, 0},  {-0.2f, 0.3f, 0.01f, 0},  {0.3f, -0.3f, 0.5f, 0},
                          {0.1f, 0.05f, -0.3f, 0}, {-0.2f, 0.3f, -0.01f, 0}, {0.3f, -0.3f, -0.5f, 0},
                          {40.0f, 40.0f, -1.0f, 0}};
  const HSBuffer where = buffer(rx, 7, HS_FORMAT_FLOAT3, sizeof rx[0]);
  float v_dc[14], v_exact[14];
  for (float& v : v_dc) v = -7.0f;
  ASSERT_HS_OK(hsVisibilityEvaluate(dc, &where, v_dc, 2));
  ASSERT_HS_OK(hsVisibilityEvaluate(exact, &where, v_exact, 2));
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(v_dc[2 * i + 1], -7.0f) << "out_stride 2 leaves the odd floats alone";
    EXPECT_GE(v_dc[2 * i], 0.0f);
    EXPECT_LE(v_dc[2 * i], 1.0f);
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(v_dc[2 * i], 1.0f, 1e-6f) << "above the sheet";  // bilinear sum rounding
  for (int i = 3; i < 6; ++i) {
    EXPECT_LT(v_dc[2 * i], 0.95f) << "below the sheet";
    EXPECT_GT(v_dc[2 * i], 0.0f);
    // One flat sheet: one cluster per texel, so dc is exact up to float sums (1e-5 relative).
    EXPECT_NEAR(v_dc[2 * i], v_exact[2 * i], 1e-5f * v_exact[2 * i] + 1e-6f);
  }
  EXPECT_EQ(v_dc[12], 1.0f) << "off the map is unshadowed";

  HSStats stats;
  std::memset(&stats, 0xff, sizeof stats);
  ASSERT_HS_OK(hsVisibilityGetStats(dc, &stats));
  EXPECT_STREQ(stats.method, "dc");
  EXPECT_STREQ(stats.backend, "cpu");
  EXPECT_EQ(stats.resolution, 128);
  EXPECT_EQ(stats.geometry_passes, 4);  // depth range, means, spread, histogram
  EXPECT_GE(stats.pass_count, 5);
  EXPECT_LE(stats.pass_count, HS_MAX_PASSES);
  int geometry = 0;
  double sum_ms = 0.0;
  for (int i = 0; i < stats.pass_count; ++i) {
    EXPECT_GT(std::strlen(stats.passes[i].name), 0u);
    EXPECT_GE(stats.passes[i].ms, 0.0);
    geometry += stats.passes[i].geometry;
    sum_ms += stats.passes[i].ms;
  }
  EXPECT_STREQ(stats.passes[0].name, "setup");
  EXPECT_EQ(geometry, stats.geometry_passes);
  EXPECT_GT(stats.build_ms, 0.0);
  EXPECT_NEAR(stats.build_ms, sum_ms, 1e-9 * sum_ms + 1e-12);  // "all stages, setup included"
  EXPECT_EQ(stats.bytes_per_texel, 48.0);                      // 4 x (L, R, B) in fp32
  EXPECT_GT(stats.fragments, 0u);
  EXPECT_GT(stats.peak_bytes, 0u);

  ASSERT_HS_OK(hsVisibilityRelease(dc));
  ASSERT_HS_OK(hsVisibilityRelease(exact));
  ASSERT_HS_OK(hsContextClearScene(ctx));
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, 0, "dc", &dc), HS_ERROR_INVALID_OPERATION,
                  "light index");  // cleared
  ASSERT_HS_OK(hsContextRelease(ctx));
  EXPECT_EQ(hsGetLastError(nullptr), HS_OK);
}

// ---------------------------------------------------------------------------------------------
// hsContextCancel from another thread stops a build. The build clears the flag when it starts, so
// the canceller keeps cancelling until the build returns; the build (an exact reference at
// 4096^2 over a dense ball, seconds of work uncancelled) checks the flag between tiles, so a
// cancel lands long before it could finish.
TEST(CApi, CancelFromAnotherThread) {
  Context ctx;
  const Hair h = ball(3000);
  const HSHairDesc d = h.desc();
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  const HSLightDesc sun = sun_desc();
  ASSERT_HS_OK(hsContextAddLight(ctx, &sun, nullptr));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 4096));

  std::atomic<bool> done{false};
  std::atomic<int> cancel_errors{0};
  std::thread canceller([&] {
    while (!done.load()) {
      if (hsContextCancel(ctx) != HS_OK) ++cancel_errors;
      std::this_thread::yield();
    }
  });
  HSVisibility vis = nullptr;
  const HSStatus status = hsBuildVisibility(ctx, 0, "exact", &vis);
  done.store(true);
  canceller.join();
  const char* message = nullptr;
  EXPECT_EQ(status, HS_ERROR_CANCELLED);
  EXPECT_EQ(hsGetLastError(&message), HS_ERROR_CANCELLED);
  EXPECT_NE(std::string(message ? message : "").find("cancel"), std::string::npos);
  EXPECT_EQ(vis, nullptr);
  EXPECT_EQ(cancel_errors.load(), 0);

  // A cancel with no build running is forgotten by the next build, which runs to completion.
  ASSERT_HS_OK(hsContextCancel(ctx));
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 64));
  ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "exact", &vis));
  ASSERT_HS_OK(hsVisibilityRelease(vis));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
TEST(CApi, ObjectVisibilityAndLightOverrides) {
  Context ctx;
  const Hair h = sheet(8, 3);
  const HSHairDesc d = h.desc();
  uint32_t hair_id = 99;
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, &hair_id));
  const HSLightDesc light = sun_desc();
  uint32_t light_id = 99;
  ASSERT_HS_OK(hsContextAddLight(ctx, &light, &light_id));
  ASSERT_HS_OK(hsContextSetObjectVisibility(ctx, HS_OBJECT_HAIR, hair_id, HS_VISIBLE_CAMERA | HS_CAST_SHADOW));
  EXPECT_HS_ERROR(hsContextSetObjectVisibility(ctx, HS_OBJECT_HAIR, hair_id + 1, 0), HS_ERROR_INVALID_ARGUMENT,
                  "was not added");
  EXPECT_HS_ERROR(hsContextSetObjectVisibility(ctx, HS_OBJECT_MESH, 0, 0), HS_ERROR_INVALID_ARGUMENT, "mesh id 0");
  EXPECT_HS_ERROR(hsContextSetObjectVisibility(ctx, HS_OBJECT_HAIR, hair_id, 8u), HS_ERROR_INVALID_ARGUMENT,
                  "unknown visibility flags");
  HSObjectKind bad_kind;
  set_raw(bad_kind, 7);
  EXPECT_HS_ERROR(hsContextSetObjectVisibility(ctx, bad_kind, 0, 0), HS_ERROR_INVALID_ARGUMENT, "kind 7");
  // Per-light softness: range-checked; a light index must exist.
  ASSERT_HS_OK(hsContextSetLightFloat(ctx, light_id, "kernel_width", 2.0f));
  EXPECT_HS_ERROR(hsContextSetLightFloat(ctx, light_id, "kernel_width", kNan), HS_ERROR_INVALID_ARGUMENT, "kernel_width");
  EXPECT_HS_ERROR(hsContextSetLightFloat(ctx, light_id, "kernel_width", 65.0f), HS_ERROR_INVALID_ARGUMENT, "[0, 64]");
  EXPECT_HS_ERROR(hsContextSetLightFloat(ctx, light_id, "softness", 1.0f), HS_ERROR_INVALID_ARGUMENT, "unknown light");
  EXPECT_HS_ERROR(hsContextSetLightFloat(ctx, light_id + 1, "kernel_width", 1.0f), HS_ERROR_INVALID_ARGUMENT,
                  "was not added");
  EXPECT_HS_ERROR(hsContextSetLightFloat(ctx, light_id, nullptr, 1.0f), HS_ERROR_INVALID_ARGUMENT, "NULL");
  // The override reaches the build: a wider kernel spreads the same sheet over more texels.
  HSVisibility soft = nullptr, sharp = nullptr;
  ASSERT_HS_OK(hsBuildVisibility(ctx, light_id, "exact", &soft));
  ASSERT_HS_OK(hsContextSetLightFloat(ctx, light_id, "kernel_width", 0.0f));  // back to the context's 0.75
  ASSERT_HS_OK(hsBuildVisibility(ctx, light_id, "exact", &sharp));
  HSStats s1, s2;
  ASSERT_HS_OK(hsVisibilityGetStats(soft, &s1));
  ASSERT_HS_OK(hsVisibilityGetStats(sharp, &s2));
  EXPECT_GT(s1.fragments, s2.fragments);
  hsVisibilityRelease(soft);
  hsVisibilityRelease(sharp);
  // A hair object that casts no shadow leaves the scene without casters.
  ASSERT_HS_OK(hsContextSetObjectVisibility(ctx, HS_OBJECT_HAIR, hair_id, HS_VISIBLE_CAMERA));
  HSVisibility none = nullptr;
  EXPECT_HS_ERROR(hsBuildVisibility(ctx, light_id, "dc", &none), HS_ERROR_INVALID_ARGUMENT, "no shadow casters");
}

// The choice names: one per value of min..max for the named-choice parameters; "" for plain numbers.
TEST(CApi, ParameterChoicesNameEveryValue) {
  uint32_t count = 0;
  ASSERT_HS_OK(hsGetParameterCount(HS_PARAMETERS_CONTEXT, &count));
  std::vector<std::string> with_choices;
  for (uint32_t i = 0; i < count; ++i) {
    HSParameterInfo info;
    ASSERT_HS_OK(hsGetParameterInfo(HS_PARAMETERS_CONTEXT, i, &info));
    const char* choices = nullptr;
    ASSERT_HS_OK(hsGetParameterChoices(HS_PARAMETERS_CONTEXT, i, &choices));
    ASSERT_NE(choices, nullptr);
    if (!*choices) continue;
    SCOPED_TRACE(info.name);
    with_choices.push_back(info.name);
    EXPECT_EQ(info.type, HS_PARAMETER_INT);
    std::vector<std::string> names;
    std::string text = choices;
    for (size_t at = 0;;) {
      const size_t bar = text.find('|', at);
      names.push_back(text.substr(at, bar - at));
      if (bar == std::string::npos) break;
      at = bar + 1;
    }
    ASSERT_EQ(double(names.size()), info.max_value - info.min_value + 1.0);
    for (const std::string& name : names) EXPECT_FALSE(name.empty());
    if (std::string(info.name) == "dcplus_init") {
      EXPECT_EQ(names, (std::vector<std::string>{"uniform", "quantile"}));
    }
    if (std::string(info.name) == "dcplus_storage") {
      EXPECT_EQ(names, (std::vector<std::string>{"fp32", "q16"}));
    }
  }
  EXPECT_EQ(with_choices, (std::vector<std::string>{"dcplus_init", "dcplus_reconstruction", "dcplus_storage",
                                                    "dcplus_occupancy"}));
  const char* choices = nullptr;
  EXPECT_HS_ERROR(hsGetParameterChoices(HS_PARAMETERS_CONTEXT, count, &choices), HS_ERROR_INVALID_ARGUMENT,
                  "parameter index");
  EXPECT_HS_ERROR(hsGetParameterChoices(HS_PARAMETERS_CONTEXT, 0, nullptr), HS_ERROR_INVALID_ARGUMENT, "out_choices");
  ASSERT_HS_OK(hsGetParameterChoices(HS_PARAMETERS_RENDER, 0, &choices));
  EXPECT_STREQ(choices, "");
}

// ---------------------------------------------------------------------------------------------
// The parameter table: every entry is a settable name whose default is what a new context holds,
// and whose range is enforced at exactly its ends (inclusive or not, as the flags say).
std::vector<HSParameterInfo> parameter_table(HSParameterTable table) {
  uint32_t count = 0;
  EXPECT_EQ(hsGetParameterCount(table, &count), HS_OK);
  std::vector<HSParameterInfo> out(count);
  for (uint32_t i = 0; i < count; ++i) EXPECT_EQ(hsGetParameterInfo(table, i, &out[i]), HS_OK);
  return out;
}

TEST(CApi, ParameterTableDescribesEveryContextParameter) {
  const std::vector<HSParameterInfo> table = parameter_table(HS_PARAMETERS_CONTEXT);
  ASSERT_EQ(table.size(), 29u);  // the names hairshadow.h's hsContextSet{Int,Float} take
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  std::vector<std::string> names;
  for (const HSParameterInfo& p : table) {
    SCOPED_TRACE(p.name ? p.name : "(null)");
    ASSERT_NE(p.name, nullptr);
    ASSERT_NE(p.units, nullptr);
    ASSERT_NE(p.description, nullptr);
    EXPECT_GT(std::strlen(p.description), 10u);
    EXPECT_EQ(std::strchr(p.description, '\n'), nullptr) << "one line";
    names.push_back(p.name);
    EXPECT_TRUE(p.type == HS_PARAMETER_INT || p.type == HS_PARAMETER_FLOAT);
    EXPECT_EQ(p.flags & ~(HS_PARAMETER_MIN_INCLUSIVE | HS_PARAMETER_MAX_INCLUSIVE), 0u);
    EXPECT_LT(p.min_value, p.max_value);
    // The default is a new context's value, and it lies in the range.
    if (p.type == HS_PARAMETER_INT) {
      int64_t v = -1;
      ASSERT_HS_OK(hsContextGetInt(ctx, p.name, &v));
      EXPECT_EQ(double(v), p.default_value);
      EXPECT_EQ(p.default_value, std::floor(p.default_value));
      ASSERT_HS_OK(hsContextSetInt(ctx, p.name, v));  // settable under its name
    } else {
      float v = -1.0f;
      ASSERT_HS_OK(hsContextGetFloat(ctx, p.name, &v));
      EXPECT_EQ(v, float(p.default_value));
      ASSERT_HS_OK(hsContextSetFloat(ctx, p.name, v));
    }
    EXPECT_TRUE((p.flags & HS_PARAMETER_MIN_INCLUSIVE) ? p.default_value >= p.min_value : p.default_value > p.min_value);
    EXPECT_TRUE((p.flags & HS_PARAMETER_MAX_INCLUSIVE) ? p.default_value <= p.max_value : p.default_value < p.max_value);
  }
  for (const char* name : {"shadow_resolution", "clusters", "uniform_bins", "osm_slices", "dom_layers", "dom_exponent",
                           "kernel_width", "receiver_bias", "mesh_bias", "init_scale", "occ_words", "occ_slabs",
                           "occ_threshold", "avsm_nodes", "moment_pairs", "moment_bias", "moment_overestimation",
                           "fom_coefficients", "opacity_scale", "threads", "memory_limit_mb", "dcplus_clusters",
                           "dcplus_init", "dcplus_init_slices", "dcplus_lloyd_steps", "dcplus_reconstruction",
                           "dcplus_storage", "dcplus_occupancy"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  hsContextRelease(ctx);

  HSParameterInfo info;
  EXPECT_HS_ERROR(hsGetParameterInfo(HS_PARAMETERS_CONTEXT, uint32_t(table.size()), &info), HS_ERROR_INVALID_ARGUMENT,
                  "parameter index");
  EXPECT_HS_ERROR(hsGetParameterInfo(HS_PARAMETERS_CONTEXT, 0, nullptr), HS_ERROR_INVALID_ARGUMENT, "out_info");
  EXPECT_HS_ERROR(hsGetParameterCount(HS_PARAMETERS_CONTEXT, nullptr), HS_ERROR_INVALID_ARGUMENT, "out_count");
  HSParameterTable bad;
  set_raw(bad, 5);
  uint32_t count = 0;
  EXPECT_HS_ERROR(hsGetParameterCount(bad, &count), HS_ERROR_INVALID_ARGUMENT, "parameter table 5");

  const std::vector<HSParameterInfo> render = parameter_table(HS_PARAMETERS_RENDER);
  std::vector<std::string> render_names;
  for (const HSParameterInfo& p : render) render_names.push_back(p.name);
  EXPECT_EQ(render_names, (std::vector<std::string>{"width", "height", "camera_filter", "oit_clusters", "ambient"}));
}

TEST(CApi, ParameterRangesAreEnforcedAtExactlyTheirEnds) {
  for (const HSParameterInfo& p : parameter_table(HS_PARAMETERS_CONTEXT)) {
    SCOPED_TRACE(p.name);
    HSContext ctx = nullptr;
    ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
    const bool is_int = p.type == HS_PARAMETER_INT;
    // Sets `value`; on success the getter returns it, on refusal the previous value stays.
    double current = p.default_value;
    const auto attempt = [&](double value, bool accepted) {
      const HSStatus status = is_int ? hsContextSetInt(ctx, p.name, int64_t(value))
                                     : hsContextSetFloat(ctx, p.name, float(value));
      if (accepted) {
        EXPECT_EQ(status, HS_OK) << value;
        if (status == HS_OK) current = value;
        else hsGetLastError(nullptr);
      } else {
        EXPECT_HS_ERROR(status, HS_ERROR_INVALID_ARGUMENT, std::string(p.name) + " must be in");
      }
      double got = 0.0;
      if (is_int) {
        int64_t v = 0;
        EXPECT_EQ(hsContextGetInt(ctx, p.name, &v), HS_OK);
        got = double(v);
      } else {
        float v = 0.0f;
        EXPECT_EQ(hsContextGetFloat(ctx, p.name, &v), HS_OK);
        got = v;
      }
      EXPECT_EQ(got, is_int ? current : double(float(current))) << "after setting " << value;
    };
    // The neighbour of a range end inside / outside the range: +-1 for integers, the adjacent
    // float for floats (the library stores and compares floats).
    const auto step = [&](double end, double direction) {
      return is_int ? end + direction : double(std::nextafter(float(end), float(direction) * kInf));
    };
    const bool lo_in = (p.flags & HS_PARAMETER_MIN_INCLUSIVE) != 0, hi_in = (p.flags & HS_PARAMETER_MAX_INCLUSIVE) != 0;
    attempt(p.min_value, lo_in);
    attempt(step(p.min_value, -1.0), false);
    attempt(step(p.min_value, +1.0), true);
    attempt(p.max_value, hi_in);
    attempt(step(p.max_value, +1.0), false);
    attempt(step(p.max_value, -1.0), true);
    hsContextRelease(ctx);
  }
}

// One radius convention: a radius is in the hair object's space and scales with the object by
// cbrt|det| (hairshadow.h). Hair handed over in object space with a transform casts the same
// shadow as the same hair in world space with the radius scaled by hand.
TEST(CApi, HairRadiusScalesWithTheObjectTransform) {
  const Hair object = sheet(24, 5);
  // M = translate(0.1, 0, 0.2) * scale(2, 2, 2), column-major.
  float m[16] = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0.1f, 0.0f, 0.2f, 1};
  Hair world = object;
  for (size_t i = 0; i < world.points(); ++i) {
    float* p = &world.xyz[3 * i];
    p[0] = 2.0f * p[0] + 0.1f, p[1] = 2.0f * p[1], p[2] = 2.0f * p[2] + 0.2f;
  }
  const auto visibility = [&](const Hair& h, const float* transform, float radius, std::vector<float>& out) {
    Context ctx;
    HSHairDesc d = h.desc();
    d.default_radius = radius;
    if (transform) std::memcpy(d.transform, transform, sizeof d.transform);
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
    const HSLightDesc light = sun_desc();
    ASSERT_HS_OK(hsContextAddLight(ctx, &light, nullptr));
    HSVisibility vis = nullptr;
    ASSERT_HS_OK(hsBuildVisibility(ctx, 0, "exact", &vis));
    std::vector<float> rx;  // a grid of receivers below the sheet
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j) rx.insert(rx.end(), {-0.8f + 0.2f * float(i), -0.8f + 0.2f * float(j), -0.3f});
    out.assign(rx.size() / 3, -1.0f);
    const HSBuffer where = buffer(rx.data(), out.size(), HS_FORMAT_FLOAT3);
    ASSERT_HS_OK(hsVisibilityEvaluate(vis, &where, out.data(), 1));
    hsVisibilityRelease(vis);
  };
  std::vector<float> transformed, by_hand, unscaled;
  visibility(object, m, 0.004f, transformed);
  visibility(world, nullptr, 0.008f, by_hand);
  visibility(world, nullptr, 0.004f, unscaled);
  ASSERT_FALSE(HasFatalFailure());
  double max_diff = 0.0, max_unscaled = 0.0;
  for (size_t i = 0; i < transformed.size(); ++i) {
    max_diff = std::max(max_diff, double(std::fabs(transformed[i] - by_hand[i])));
    max_unscaled = std::max(max_unscaled, double(std::fabs(transformed[i] - unscaled[i])));
  }
  // The two differ only by float rounding of the transformed points (an ulp or so): 1e-5.
  EXPECT_LT(max_diff, 1e-5);
  // The test can tell: keeping the radius unscaled changes V by far more.
  EXPECT_GT(max_unscaled, 0.05);
}

TEST(CApi, TransformsMustBeAffine) {
  Context ctx;
  const Hair h = sheet(4, 3);
  HSHairDesc d = h.desc();
  const float row_major_translation[16] = {1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::memcpy(d.transform, row_major_translation, sizeof d.transform);
  EXPECT_HS_ERROR(hsContextAddHair(ctx, &d, nullptr), HS_ERROR_INVALID_ARGUMENT, "hair: transform: the bottom row");
  const float tri[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint32_t idx[3] = {0, 1, 2};
  HSMeshDesc mesh;
  std::memset(&mesh, 0, sizeof mesh);
  mesh.positions = buffer(tri, 3, HS_FORMAT_FLOAT3);
  mesh.indices = buffer(idx, 3, HS_FORMAT_UINT32);
  std::memcpy(mesh.transform, row_major_translation, sizeof mesh.transform);
  EXPECT_HS_ERROR(hsContextAddMesh(ctx, &mesh, nullptr), HS_ERROR_INVALID_ARGUMENT, "mesh: transform: the bottom row");
  // A singular transform (an object scaled to 0) is accepted: its strands get radius 0.
  const float zero_scale[16] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 2, 3, 1};
  std::memcpy(d.transform, zero_scale, sizeof d.transform);
  ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
}
