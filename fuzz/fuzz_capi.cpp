// libFuzzer: the C API driven by arbitrary call sequences. Each input is a program: a series of
// operations (create, add hair / mesh / light with arbitrary descriptors, strides, counts and enum
// values, set parameters by name with arbitrary values, build, evaluate, render, read images,
// cancel, release, and calls with stale, wrong-kind and made-up handles). The findings are
// crashes, sanitizer reports, leaks, HS_ERROR_INTERNAL, a failure without a message, and an
// unknown status. Descriptors always point at real memory (a caller that lies about its buffers
// is outside the contract): counts and strides are clamped to the arena they view.
// Two limits keep one input fast: memory_limit_mb <= 256 and shadow_resolution, image sizes
// <= 256 where the program would go higher (a larger value is replaced before the call).
// clang's header; a gcc build (the replay test) names it by path, since adding clang's include
// folder to gcc's search path would shadow gcc's own <stddef.h>.
#ifdef HS_FDP_HEADER
#include HS_FDP_HEADER
#else
#include <fuzzer/FuzzedDataProvider.h>
#endif

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "hairshadow.h"

namespace {

[[noreturn]] void finding(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::abort();
}

void check(HSStatus s, const char* call) {
  if (s == HS_OK) return;
  const char* message = nullptr;
  const HSStatus last = hsGetLastError(&message);
  if (s < HS_OK || s > HS_ERROR_INTERNAL) finding(std::string(call) + ": unknown status " + std::to_string(int(s)));
  if (s == HS_ERROR_INTERNAL) finding(std::string(call) + ": internal error: " + (message ? message : ""));
  if (last != s) finding(std::string(call) + ": hsGetLastError disagrees with the returned status");
  if (!message || !*message) finding(std::string(call) + ": failure without a message");
}

template <class Enum>
Enum raw_enum(int32_t v) {
  Enum e;
  std::memcpy(&e, &v, sizeof v);
  return e;
}

struct Program {
  FuzzedDataProvider& in;
  std::vector<uint8_t> arena;  // what every buffer descriptor views
  std::vector<HSContext> contexts;
  std::vector<HSVisibility> maps;
  std::vector<HSImage> images;
  std::vector<void*> dead;  // released handles, passed again on purpose

  explicit Program(FuzzedDataProvider& p) : in(p) {
    arena = in.ConsumeBytes<uint8_t>(in.ConsumeIntegralInRange<size_t>(0, 8192));
    arena.resize(arena.size() + 64);  // room for small fixed buffers
  }

  HSFormat format() {
    static const int32_t formats[] = {0, 1, 2, 3, 4, 10, 11, 5, -1, 1000};
    return raw_enum<HSFormat>(formats[in.ConsumeIntegralInRange<size_t>(0, 9)]);
  }

  // A descriptor viewing the arena: arbitrary format, stride and count, clamped so it stays inside.
  HSBuffer buffer() {
    HSBuffer b;
    std::memset(&b, 0, sizeof b);
    if (in.ConsumeBool()) return b;  // absent
    b.format = format();
    b.stride = in.ConsumeBool() ? 0 : in.ConsumeIntegralInRange<size_t>(0, 64);
    const size_t start = in.ConsumeIntegralInRange<size_t>(0, arena.size() - 1);
    b.data = arena.data() + start;
    const size_t element = 16, step = b.stride ? b.stride : element;
    const size_t room = arena.size() - start;
    const size_t max_count = room >= element ? (room - element) / step + 1 : 0;
    b.count = in.ConsumeIntegralInRange<size_t>(0, max_count);
    if (in.ConsumeIntegralInRange<int>(0, 50) == 0) b.data = nullptr;  // NULL with a count: refused
    return b;
  }

  void fill_floats(float* v, int n) {
    for (int i = 0; i < n; ++i) {
      switch (in.ConsumeIntegralInRange<int>(0, 7)) {
        case 0: v[i] = 0.0f; break;
        case 1: v[i] = 1.0f; break;
        case 2: v[i] = -1.0f; break;
        case 3: v[i] = __builtin_nanf(""); break;
        case 4: v[i] = __builtin_inff(); break;
        default: v[i] = in.ConsumeFloatingPointInRange<float>(-10.0f, 10.0f);
      }
    }
  }

  template <class T>
  T pick(std::vector<T>& v) {
    switch (in.ConsumeIntegralInRange<int>(0, 9)) {
      case 0: return nullptr;
      case 1: return reinterpret_cast<T>(dead.empty() ? nullptr : dead[in.ConsumeIntegralInRange<size_t>(0, dead.size() - 1)]);
      case 2: return reinterpret_cast<T>(arena.data());  // made up: never a handle
      case 3: {  // another kind's handle
        if (!images.empty()) return reinterpret_cast<T>(images.back());
        if (!maps.empty()) return reinterpret_cast<T>(maps.back());
        return contexts.empty() ? nullptr : reinterpret_cast<T>(contexts.back());
      }
      default: return v.empty() ? nullptr : v[in.ConsumeIntegralInRange<size_t>(0, v.size() - 1)];
    }
  }

  template <class T>
  void release(std::vector<T>& v, HSStatus (*fn)(T), const char* name) {
    T h = pick(v);
    const HSStatus s = fn(h);
    check(s, name);
    if (s == HS_OK && h) {
      for (size_t i = 0; i < v.size(); ++i)
        if (v[i] == h) v.erase(v.begin() + std::ptrdiff_t(i));
      dead.push_back(reinterpret_cast<void*>(h));
    }
  }

  void step() {
    switch (in.ConsumeIntegralInRange<int>(0, 15)) {
      case 0: {
        if (contexts.size() >= 3) return;
        static const char* backends[] = {"cpu", "auto", "cpu", "gpu", ""};
        HSContext c = nullptr;
        const HSStatus s = hsContextCreate(backends[in.ConsumeIntegralInRange<int>(0, 4)], &c);
        check(s, "hsContextCreate");
        if (s == HS_OK) {
          contexts.push_back(c);
          check(hsContextSetInt(c, "memory_limit_mb", 256), "hsContextSetInt");
          check(hsContextSetInt(c, "shadow_resolution", 64), "hsContextSetInt");
          check(hsContextSetInt(c, "threads", 1), "hsContextSetInt");
        }
        return;
      }
      case 1: {
        HSHairDesc d;
        std::memset(&d, 0, sizeof d);
        d.points = buffer();
        d.strand_offsets = buffer();
        d.radius = buffer();
        d.opacity = buffer();
        d.color = buffer();
        fill_floats(&d.default_radius, 1);
        fill_floats(&d.default_opacity, 1);
        if (in.ConsumeBool()) fill_floats(d.transform, 16);
        if (in.ConsumeBool()) {
          d.use_melanin = in.ConsumeIntegralInRange<int32_t>(-1, 2);
          fill_floats(d.base_color, 3);
          fill_floats(&d.melanin, 1);
          fill_floats(&d.roughness, 1);
          fill_floats(&d.opacity_scale, 1);
          fill_floats(&d.radius_scale, 1);
        }
        uint32_t id = 0;
        check(hsContextAddHair(pick(contexts), in.ConsumeBool() ? &d : nullptr, &id), "hsContextAddHair");
        return;
      }
      case 2: {
        HSMeshDesc d;
        std::memset(&d, 0, sizeof d);
        d.positions = buffer();
        d.indices = buffer();
        d.normals = buffer();
        if (in.ConsumeBool()) fill_floats(d.transform, 16);
        fill_floats(d.color, 3);
        check(hsContextAddMesh(pick(contexts), &d, nullptr), "hsContextAddMesh");
        return;
      }
      case 3: {
        HSLightDesc l;
        std::memset(&l, 0, sizeof l);
        l.type = raw_enum<HSLightType>(in.ConsumeIntegralInRange<int32_t>(-1, 4));
        l.shadow_resolution = in.ConsumeBool() ? 0 : in.ConsumeIntegralInRange<int32_t>(-8, 256);
        fill_floats(l.position, 3);
        fill_floats(l.direction, 3);
        fill_floats(l.color, 3);
        fill_floats(&l.power, 1);
        fill_floats(&l.spot_size, 4);  // spot_size, spot_blend, angle, size
        check(hsContextAddLight(pick(contexts), &l, nullptr), "hsContextAddLight");
        return;
      }
      case 4: {
        uint32_t count = 0;
        check(hsGetParameterCount(HS_PARAMETERS_CONTEXT, &count), "hsGetParameterCount");
        HSParameterInfo info;
        const uint32_t index = in.ConsumeIntegralInRange<uint32_t>(0, count);
        const HSStatus s = hsGetParameterInfo(HS_PARAMETERS_CONTEXT, index, &info);
        check(s, "hsGetParameterInfo");
        std::string name = s == HS_OK ? info.name : in.ConsumeRandomLengthString(16);
        double value = in.ConsumeFloatingPoint<double>();
        if (in.ConsumeBool()) value = double(in.ConsumeIntegralInRange<int64_t>(-20000, 20000));
        if ((name == "memory_limit_mb" && value > 256) || (name == "shadow_resolution" && value > 256)) value = 256;
        if (name == "threads" && value > 2) value = 2;
        HSContext c = pick(contexts);
        if (in.ConsumeBool()) check(hsContextSetInt(c, name.c_str(), int64_t(value > 9e18 || value < -9e18 || value != value ? 0 : value)), "hsContextSetInt");
        else check(hsContextSetFloat(c, name.c_str(), float(value)), "hsContextSetFloat");
        int64_t iv;
        float fv;
        check(hsContextGetInt(c, name.c_str(), &iv), "hsContextGetInt");
        check(hsContextGetFloat(c, name.c_str(), &fv), "hsContextGetFloat");
        return;
      }
      case 5: {
        static const char* methods[] = {"dc", "dc-fused", "exact", "uniform", "osm", "dom", "depth", "nope", ""};
        HSVisibility v = nullptr;
        const HSStatus s = hsBuildVisibility(pick(contexts), in.ConsumeIntegralInRange<uint32_t>(0, 3),
                                             in.ConsumeBool() ? methods[in.ConsumeIntegralInRange<int>(0, 8)] : nullptr, &v);
        check(s, "hsBuildVisibility");
        if (s == HS_OK) maps.push_back(v);
        return;
      }
      case 6: {
        HSBuffer p = buffer();
        std::vector<float> out(p.count * 4 + 1);
        const size_t stride = in.ConsumeIntegralInRange<size_t>(0, 4);
        check(hsVisibilityEvaluate(pick(maps), &p, out.data(), stride), "hsVisibilityEvaluate");
        HSStats st;
        check(hsVisibilityGetStats(pick(maps), &st), "hsVisibilityGetStats");
        return;
      }
      case 7: {
        HSCameraDesc c;
        std::memset(&c, 0, sizeof c);
        c.type = raw_enum<HSCameraType>(in.ConsumeIntegralInRange<int32_t>(-1, 2));
        c.sensor_fit = raw_enum<HSSensorFit>(in.ConsumeIntegralInRange<int32_t>(-1, 3));
        fill_floats(c.camera_to_world, 16);
        if (in.ConsumeBool()) {  // a plausible camera at (0, -6, 0) looking at the origin
          std::memset(c.camera_to_world, 0, sizeof c.camera_to_world);
          c.camera_to_world[0] = 1, c.camera_to_world[6] = -1, c.camera_to_world[9] = 1, c.camera_to_world[13] = -6,
          c.camera_to_world[15] = 1;
        }
        fill_floats(&c.lens_mm, 8);
        if (in.ConsumeBool()) c.lens_mm = 50, c.sensor_width_mm = 36, c.sensor_height_mm = 24, c.clip_start = 0.1f, c.clip_end = 100;
        check(hsContextSetCamera(pick(contexts), &c), "hsContextSetCamera");
        return;
      }
      case 8: {
        HSRenderDesc r;
        std::memset(&r, 0, sizeof r);
        static const int32_t sizes[] = {-5, 0, 1, 7, 33, 64, 20000};
        r.width = sizes[in.ConsumeIntegralInRange<int>(0, 6)];
        r.height = sizes[in.ConsumeIntegralInRange<int>(0, 6)];
        if (r.width > 256) r.width = in.ConsumeBool() ? 256 : 20000;
        if (r.width * int64_t(r.height) > 64 * 64) r.height = 1;
        static const char* oit[] = {nullptr, "clustered", "sorted", "dc", "bogus"};
        static const char* methods[] = {nullptr, "dc", "osm", "depth", "bogus"};
        r.oit = oit[in.ConsumeIntegralInRange<int>(0, 4)];
        r.shadow_method = methods[in.ConsumeIntegralInRange<int>(0, 4)];
        fill_floats(&r.ambient, 2);
        r.oit_clusters = in.ConsumeIntegralInRange<int32_t>(-1, 9);
        HSImage img = nullptr;
        const HSStatus s = hsRender(pick(contexts), &r, &img);
        check(s, "hsRender");
        if (s == HS_OK) images.push_back(img);
        return;
      }
      case 9: {
        HSImage img = pick(images);
        int32_t w = 0, h = 0;
        check(hsImageGetSize(img, &w, &h), "hsImageGetSize");
        static const char* channels[] = {"rgba", "depth", "hair_alpha", "visibility", "nope"};
        std::vector<float> out(size_t(64 * 64 * 4));
        const size_t count = in.ConsumeIntegralInRange<size_t>(0, out.size());
        check(hsImageGetChannel(img, channels[in.ConsumeIntegralInRange<int>(0, 4)], out.data(), count),
              "hsImageGetChannel");
        HSRenderStats st;
        check(hsImageGetStats(img, &st), "hsImageGetStats");
        return;
      }
      case 10: check(hsContextCancel(pick(contexts)), "hsContextCancel"); return;
      case 11: check(hsContextClearScene(pick(contexts)), "hsContextClearScene"); return;
      case 12: {
        check(hsContextSetObjectVisibility(pick(contexts), raw_enum<HSObjectKind>(in.ConsumeIntegralInRange<int32_t>(-1, 2)),
                                           in.ConsumeIntegralInRange<uint32_t>(0, 3), in.ConsumeIntegralInRange<uint32_t>(0, 5)),
              "hsContextSetObjectVisibility");
        float v;
        fill_floats(&v, 1);
        check(hsContextSetLightFloat(pick(contexts), in.ConsumeIntegralInRange<uint32_t>(0, 2),
                                     in.ConsumeBool() ? "kernel_width" : "bogus", v),
              "hsContextSetLightFloat");
        return;
      }
      case 13: release(contexts, hsContextRelease, "hsContextRelease"); return;
      case 14: release(maps, hsVisibilityRelease, "hsVisibilityRelease"); return;
      case 15: release(images, hsImageRelease, "hsImageRelease"); return;
    }
  }

  ~Program() {  // what the program left open is released, so a leak report means a library leak
    for (HSImage i : images) hsImageRelease(i);
    for (HSVisibility v : maps) hsVisibilityRelease(v);
    for (HSContext c : contexts) hsContextRelease(c);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider provider(data, size);
  Program program(provider);
  for (int i = 0; i < 64 && provider.remaining_bytes() > 0; ++i) program.step();
  return 0;
}
