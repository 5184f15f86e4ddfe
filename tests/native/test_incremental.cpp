// Incremental frames through the C API: a context keeps each light's visibility map between
// hsRender calls while its inputs are unchanged (camera moves, colour-only changes), rebuilds only
// the maps a change reaches, and every image equals the one a fresh context renders for the same
// scene. Pixels are compared exactly (bit for bit): map builds and the camera view are
// deterministic, so a reused map and a rebuilt one give identical floats; any tolerance here would
// hide a stale map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "hairshadow.h"
#include "test_scenes.h"

namespace {

using hs_test::api::buffer;
using hs_test::api::camera_at;

// A ball of radial strands (a head of hair in miniature) with a material that a test can change.
struct Hair : hs_test::api::Ball {
  float color[3] = {0.6f, 0.4f, 0.25f};
  float radius_scale = 1.0f;
  using Ball::Ball;
  HSHairDesc desc() const {
    HSHairDesc d = Ball::desc();
    d.use_melanin = 0;
    for (int i = 0; i < 3; ++i) d.base_color[i] = color[i], d.tint[i] = 1.0f;
    d.roughness = 0.3f;
    d.radial_roughness = 0.3f;
    d.opacity_scale = 1.0f;
    d.radius_scale = radius_scale;
    return d;
  }
};

// Five points per strand over `length` from radius 0.6, offset by `shift` in x.
Hair ball(int n, float shift = 0.0f, float length = 0.4f) {
  Hair h(n, 5, length / 4.0f, shift);
  h.default_radius = 0.01f;
  return h;
}

// A quad floor under the hair (a mesh caster and receiver).
struct Floor {
  std::vector<float> xyz{-3, -3, -1.2f, 3, -3, -1.2f, 3, 3, -1.2f, -3, 3, -1.2f};
  std::vector<uint32_t> tri{0, 1, 2, 0, 2, 3};
  HSMeshDesc desc() const {
    HSMeshDesc d;
    std::memset(&d, 0, sizeof d);
    d.positions = buffer(xyz.data(), 4, HS_FORMAT_FLOAT3);
    d.indices = buffer(tri.data(), tri.size(), HS_FORMAT_UINT32);
    return d;
  }
};

HSLightDesc point_light(float x, float y, float z) { return hs_test::api::point_light_desc(x, y, z); }
HSLightDesc sun_light(float dx, float dy, float dz) { return hs_test::api::sun_desc(dx, dy, dz); }

struct Frame {
  std::vector<float> rgba;
  HSRenderStats stats{};
};

// The scene a test changes, replayed into a fresh context for the reference image.
struct SceneSpec {
  std::vector<Hair> hair;
  bool floor = true;
  std::vector<HSLightDesc> lights;
  HSCameraDesc camera = camera_at(4.0f, -5.0f, 2.5f);
};

constexpr int kW = 96, kH = 72;

void setup_context(HSContext ctx) {
  ASSERT_HS_OK(hsContextSetInt(ctx, "shadow_resolution", 128));
  ASSERT_HS_OK(hsContextSetInt(ctx, "threads", 2));
}

void submit(HSContext ctx, const SceneSpec& s) {
  for (const Hair& h : s.hair) {
    const HSHairDesc d = h.desc();
    ASSERT_HS_OK(hsContextAddHair(ctx, &d, nullptr));
  }
  if (s.floor) {
    const Floor f;
    const HSMeshDesc d = f.desc();
    ASSERT_HS_OK(hsContextAddMesh(ctx, &d, nullptr));
  }
  for (const HSLightDesc& l : s.lights) ASSERT_HS_OK(hsContextAddLight(ctx, &l, nullptr));
  ASSERT_HS_OK(hsContextSetCamera(ctx, &s.camera));
}

void render(HSContext ctx, Frame& out) {
  const HSRenderDesc rd = hs_test::api::render_desc(kW, kH);
  HSImage image = nullptr;
  ASSERT_HS_OK(hsRender(ctx, &rd, &image));
  out.rgba.assign(size_t(kW) * kH * 4, -1.0f);
  ASSERT_HS_OK(hsImageGetChannel(image, "rgba", out.rgba.data(), out.rgba.size()));
  ASSERT_HS_OK(hsImageGetStats(image, &out.stats));
  ASSERT_HS_OK(hsImageRelease(image));
}

// What a new context renders for `s`: every map built.
void fresh(const SceneSpec& s, Frame& out) {
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  setup_context(ctx);
  submit(ctx, s);
  render(ctx, out);
  EXPECT_EQ(out.stats.maps_reused, 0);
  hsContextRelease(ctx);
}

// Identical floats, with the first difference named.
void expect_same_pixels(const Frame& a, const Frame& b, const char* what) {
  ASSERT_EQ(a.rgba.size(), b.rgba.size()) << what;
  size_t differing = 0, first = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i)
    if (a.rgba[i] != b.rgba[i] && differing++ == 0) first = i;
  EXPECT_EQ(differing, 0u) << what << ": first at float " << first << " (" << a.rgba[first] << " vs "
                           << b.rgba[first] << ")";
}

// How many floats differ (so a test can assert that a change is visible at all).
size_t differing(const Frame& a, const Frame& b) {
  size_t n = 0;
  for (size_t i = 0; i < a.rgba.size() && i < b.rgba.size(); ++i) n += a.rgba[i] != b.rgba[i];
  return n;
}

struct Live {
  HSContext ctx = nullptr;
  SceneSpec spec;
  explicit Live(SceneSpec s) : spec(std::move(s)) {
    EXPECT_EQ(hsContextCreate("cpu", &ctx), HS_OK);
    setup_context(ctx);
    submit(ctx, spec);
  }
  ~Live() { hsContextRelease(ctx); }
};

SceneSpec two_light_scene() {
  SceneSpec s;
  s.hair.push_back(ball(300));
  s.lights.push_back(point_light(3.0f, -2.0f, 4.0f));
  s.lights.push_back(sun_light(-0.5f, 0.3f, -1.0f));
  return s;
}

}  // namespace

TEST(Incremental, StructSizeMatchesTheHeader) {
  EXPECT_EQ(hsGetStructSize(HS_STRUCT_RENDER_STATS), sizeof(HSRenderStats));
  EXPECT_EQ(sizeof(HSRenderStats), 48u) << "the 0.1 fields, then maps_reused, maps_built, reused_lights";
}

TEST(Incremental, CameraOnlyChangeReusesEveryMapAndMatchesAFreshRender) {
  Live live(two_light_scene());
  Frame first, second;
  render(live.ctx, first);
  EXPECT_EQ(first.stats.maps_built, 2);
  EXPECT_EQ(first.stats.maps_reused, 0);
  EXPECT_GT(first.stats.shadow_ms, 0.0);

  live.spec.camera = camera_at(-3.0f, -5.5f, 1.5f);  // an orbit
  ASSERT_HS_OK(hsContextSetCamera(live.ctx, &live.spec.camera));
  render(live.ctx, second);
  EXPECT_EQ(second.stats.maps_reused, 2);
  EXPECT_EQ(second.stats.maps_built, 0);
  EXPECT_EQ(second.stats.reused_lights, 3u);
  EXPECT_EQ(second.stats.shadow_ms, 0.0) << "no map was built";
  EXPECT_GT(differing(first, second), size_t(kW * kH / 10)) << "the orbit changes the image";

  Frame reference;
  fresh(live.spec, reference);
  EXPECT_EQ(reference.stats.maps_built, 2);
  expect_same_pixels(second, reference, "orbit with reused maps vs fresh context");
}

TEST(Incremental, LightChangeRebuildsOnlyThatLight) {
  Live live(two_light_scene());
  Frame before, after;
  render(live.ctx, before);
  live.spec.lights[1] = sun_light(0.6f, 0.2f, -1.0f);  // the sun turns
  ASSERT_HS_OK(hsContextUpdateLight(live.ctx, 1, &live.spec.lights[1]));
  render(live.ctx, after);
  EXPECT_EQ(after.stats.maps_reused, 1);
  EXPECT_EQ(after.stats.maps_built, 1);
  EXPECT_EQ(after.stats.reused_lights, 1u) << "light 0 kept, light 1 rebuilt";
  EXPECT_GT(differing(before, after), 0u) << "the moved light changes the shadows";
  Frame reference;
  fresh(live.spec, reference);
  expect_same_pixels(after, reference, "light update vs fresh context");

  // A light's colour and power shade but do not shadow: the map stays.
  Frame brighter;
  live.spec.lights[0].power *= 2.0f;
  ASSERT_HS_OK(hsContextUpdateLight(live.ctx, 0, &live.spec.lights[0]));
  render(live.ctx, brighter);
  EXPECT_EQ(brighter.stats.maps_reused, 2);
  EXPECT_GT(differing(after, brighter), 0u);
  fresh(live.spec, reference);
  expect_same_pixels(brighter, reference, "light power change vs fresh context");
}

TEST(Incremental, RemovedLightKeepsTheOthersMaps) {
  Live live(two_light_scene());
  Frame before, after, reference;
  render(live.ctx, before);
  ASSERT_HS_OK(hsContextRemoveLight(live.ctx, 0));
  live.spec.lights.erase(live.spec.lights.begin());
  render(live.ctx, after);
  EXPECT_EQ(after.stats.lights, 1);
  EXPECT_EQ(after.stats.maps_reused, 1) << "the sun (now index 0) kept its map";
  fresh(live.spec, reference);
  expect_same_pixels(after, reference, "light removed vs fresh context");
  EXPECT_EQ(hsContextRemoveLight(live.ctx, 1), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsGetLastError(nullptr), HS_ERROR_INVALID_ARGUMENT);
}

TEST(Incremental, UpdatedHairMatchesAFreshContextWithTheNewHair) {
  Live live(two_light_scene());
  Frame before, after, reference;
  render(live.ctx, before);
  live.spec.hair[0] = ball(300, 0.0f, 0.7f);  // longer hair: casts differently
  const HSHairDesc d = live.spec.hair[0].desc();
  ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 0, &d));
  render(live.ctx, after);
  EXPECT_EQ(after.stats.maps_reused, 0) << "a caster changed: every light's view is fitted to the casters";
  EXPECT_EQ(after.stats.maps_built, 2);
  EXPECT_GT(differing(before, after), 0u);
  fresh(live.spec, reference);
  expect_same_pixels(after, reference, "hair update vs fresh context");
}

TEST(Incremental, MaterialColourChangeReusesMapsButRadiusScaleRebuilds) {
  Live live(two_light_scene());
  Frame before, recoloured, thicker, reference;
  render(live.ctx, before);
  live.spec.hair[0].color[0] = 0.1f, live.spec.hair[0].color[2] = 0.7f;
  HSHairDesc d = live.spec.hair[0].desc();
  ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 0, &d));
  render(live.ctx, recoloured);
  EXPECT_EQ(recoloured.stats.maps_reused, 2) << "a colour casts nothing new";
  EXPECT_GT(differing(before, recoloured), 0u);
  fresh(live.spec, reference);
  expect_same_pixels(recoloured, reference, "recoloured hair vs fresh context");

  live.spec.hair[0].radius_scale = 2.0f;
  d = live.spec.hair[0].desc();
  ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 0, &d));
  render(live.ctx, thicker);
  EXPECT_EQ(thicker.stats.maps_built, 2) << "thicker strands cast more shadow";
  fresh(live.spec, reference);
  expect_same_pixels(thicker, reference, "radius-scaled hair vs fresh context");
}

TEST(Incremental, RemovedHairAndMeshMatchAFreshContextWithout) {
  SceneSpec spec = two_light_scene();
  spec.hair.push_back(ball(120, 1.8f));  // a second groom, id 1
  Live live(spec);
  Frame before, after, reference;
  render(live.ctx, before);
  ASSERT_HS_OK(hsContextRemoveObject(live.ctx, HS_OBJECT_HAIR, 0));
  render(live.ctx, after);
  EXPECT_EQ(after.stats.maps_built, 2);
  SceneSpec without = live.spec;
  without.hair.erase(without.hair.begin());
  fresh(without, reference);
  expect_same_pixels(after, reference, "hair 0 removed vs fresh context without it");

  // Ids stay: hair 1 is still hair 1; hair 0 is gone for good.
  const HSHairDesc d = without.hair[0].desc();
  ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 1, &d));
  EXPECT_EQ(hsContextUpdateHair(live.ctx, 0, &d), HS_ERROR_INVALID_OPERATION);
  const char* message = nullptr;
  EXPECT_EQ(hsGetLastError(&message), HS_ERROR_INVALID_OPERATION);
  EXPECT_NE(std::string(message).find("removed"), std::string::npos) << message;
  EXPECT_EQ(hsContextRemoveObject(live.ctx, HS_OBJECT_HAIR, 0), HS_ERROR_INVALID_OPERATION);
  EXPECT_EQ(hsContextUpdateHair(live.ctx, 7, &d), HS_ERROR_INVALID_ARGUMENT);
  hsGetLastError(nullptr);

  // The floor goes too: the same as a scene that never had it.
  Frame no_floor;
  ASSERT_HS_OK(hsContextRemoveObject(live.ctx, HS_OBJECT_MESH, 0));
  render(live.ctx, no_floor);
  without.floor = false;
  fresh(without, reference);
  expect_same_pixels(no_floor, reference, "floor removed vs fresh context without it");
}

TEST(Incremental, UpdatedMeshRebuildsAndMatches) {
  Live live(two_light_scene());
  Frame before, after;
  render(live.ctx, before);
  Floor raised;
  for (size_t i = 2; i < raised.xyz.size(); i += 3) raised.xyz[i] = -0.9f;
  const HSMeshDesc d = raised.desc();
  ASSERT_HS_OK(hsContextUpdateMesh(live.ctx, 0, &d));
  render(live.ctx, after);
  EXPECT_EQ(after.stats.maps_built, 2) << "meshes are casters";
  EXPECT_GT(differing(before, after), 0u);
  // The reference: a fresh context with the raised floor.
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  setup_context(ctx);
  SceneSpec s = live.spec;
  s.floor = false;
  submit(ctx, s);
  ASSERT_HS_OK(hsContextAddMesh(ctx, &d, nullptr));
  Frame reference;
  render(ctx, reference);
  hsContextRelease(ctx);
  expect_same_pixels(after, reference, "mesh update vs fresh context");
}

TEST(Incremental, CoarseAndFullPassesKeepTheirOwnMaps) {
  Live live(two_light_scene());
  Frame full, coarse, full_again, coarse_again;
  render(live.ctx, full);
  ASSERT_HS_OK(hsContextSetInt(live.ctx, "shadow_resolution", 32));
  render(live.ctx, coarse);
  EXPECT_EQ(coarse.stats.maps_built, 2) << "another resolution is another map";
  ASSERT_HS_OK(hsContextSetInt(live.ctx, "shadow_resolution", 128));
  render(live.ctx, full_again);
  EXPECT_EQ(full_again.stats.maps_reused, 2);
  expect_same_pixels(full, full_again, "full pass after a coarse one");
  ASSERT_HS_OK(hsContextSetInt(live.ctx, "shadow_resolution", 32));
  render(live.ctx, coarse_again);
  EXPECT_EQ(coarse_again.stats.maps_reused, 2);
  expect_same_pixels(coarse, coarse_again, "coarse pass again");
  // threads never changes results, so it does not drop maps either.
  ASSERT_HS_OK(hsContextSetInt(live.ctx, "threads", 1));
  render(live.ctx, coarse_again);
  EXPECT_EQ(coarse_again.stats.maps_reused, 2);
  ASSERT_HS_OK(hsContextDropMaps(live.ctx));
  render(live.ctx, coarse_again);
  EXPECT_EQ(coarse_again.stats.maps_built, 2) << "hsContextDropMaps frees them";
  expect_same_pixels(coarse, coarse_again, "coarse pass after dropping the maps");
}

TEST(Incremental, BadUpdatesAreRefusedAndChangeNothing) {
  Live live(two_light_scene());
  Frame before, after;
  render(live.ctx, before);
  Hair broken = ball(10);
  broken.xyz[4] = NAN;
  const HSHairDesc bad = broken.desc();
  EXPECT_EQ(hsContextUpdateHair(live.ctx, 0, &bad), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsGetLastError(nullptr), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextUpdateHair(live.ctx, 0, nullptr), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextUpdateMesh(live.ctx, 3, nullptr), HS_ERROR_INVALID_ARGUMENT);
  HSLightDesc light = live.spec.lights[0];
  light.position[0] = INFINITY;
  EXPECT_EQ(hsContextUpdateLight(live.ctx, 0, &light), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextUpdateLight(live.ctx, 9, &live.spec.lights[0]), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextRemoveObject(live.ctx, HSObjectKind(5), 0), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextUpdateHair(nullptr, 0, &bad), HS_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(hsContextDropMaps(nullptr), HS_ERROR_INVALID_ARGUMENT);
  hsGetLastError(nullptr);
  render(live.ctx, after);
  EXPECT_EQ(after.stats.maps_reused, 2) << "refused updates changed nothing";
  expect_same_pixels(before, after, "after refused updates");
}

namespace {

// A frame at `step` (HSRenderDesc.camera_strand_step) with its hair coverage and stage timings.
struct StepFrame {
  Frame frame;
  double hair_alpha = 0.0;
  std::vector<HSPassStats> timings;
};

void render_step(HSContext ctx, int step, StepFrame& out, int w = kW, int h = kH) {
  HSRenderDesc rd = hs_test::api::render_desc(w, h);
  rd.camera_strand_step = step;
  HSImage image = nullptr;
  ASSERT_HS_OK(hsRender(ctx, &rd, &image));
  out.frame.rgba.assign(size_t(w) * h * 4, -1.0f);
  ASSERT_HS_OK(hsImageGetChannel(image, "rgba", out.frame.rgba.data(), out.frame.rgba.size()));
  std::vector<float> alpha(size_t(w) * h, -1.0f);
  ASSERT_HS_OK(hsImageGetChannel(image, "hair_alpha", alpha.data(), alpha.size()));
  out.hair_alpha = 0.0;
  for (float a : alpha) out.hair_alpha += a;
  ASSERT_HS_OK(hsImageGetStats(image, &out.frame.stats));
  uint32_t count = 0;
  ASSERT_HS_OK(hsImageGetTimings(image, nullptr, 0, &count));
  out.timings.resize(count);
  uint32_t again = 0;
  ASSERT_HS_OK(hsImageGetTimings(image, out.timings.data(), count, &again));
  EXPECT_EQ(again, count);
  ASSERT_HS_OK(hsImageRelease(image));
}

bool has_stage(const StepFrame& f, const std::string& name) {
  for (const HSPassStats& p : f.timings)
    if (name == p.name) return true;
  return false;
}

}  // namespace

// The viewport's coarse pass draws every n-th strand in the camera view: the maps are those of
// every strand (reused, not rebuilt: the casters did not change), the camera makes fewer fragments,
// and the hair covers about as much of the image.
TEST(Incremental, CameraStrandStepThinsTheCameraViewOnly) {
  SceneSpec spec;
  spec.hair.push_back(ball(2000, 0.0f, 0.6f));
  spec.hair.back().default_radius = 0.002f;  // thin: well under a pixel, where coverage ~ opacity x width
  spec.lights.push_back(sun_light(-0.5f, 0.3f, -1.0f));
  Live live(spec);
  StepFrame every, zero, thinned;
  render_step(live.ctx, 1, every);
  EXPECT_EQ(every.frame.stats.maps_built, 1);
  render_step(live.ctx, 0, zero);
  expect_same_pixels(zero.frame, every.frame, "step 0 means every strand");
  render_step(live.ctx, 4, thinned);
  EXPECT_EQ(thinned.frame.stats.maps_reused, 1) << "the shadows are cast by every strand: the map is kept";
  EXPECT_EQ(thinned.frame.stats.maps_built, 0);
  EXPECT_LT(thinned.frame.stats.camera_fragments, every.frame.stats.camera_fragments * 3 / 4)
      << every.frame.stats.camera_fragments << " fragments with every strand";
  // Coverage: a quarter of the strands at 1/0.6 the opacity (capped at 1) and 4 x 0.6 the width
  // cover the same in the thin limit; where strands overlap, fewer, denser ones cover a little
  // less or more, so the total hair alpha is held to 10 % (measured 0.7 %, printed below; no
  // compensation would give 75 % less, widening without the opacity cap would overshoot).
  ASSERT_GT(every.hair_alpha, 10.0) << "the ball is in view";
  const double ratio = thinned.hair_alpha / every.hair_alpha;
  EXPECT_NEAR(ratio, 1.0, 0.10) << "hair alpha with every 4th strand / every strand";
  std::printf("camera_strand_step 4: fragments %llu -> %llu, hair alpha ratio %.3f\n",
              (unsigned long long)every.frame.stats.camera_fragments,
              (unsigned long long)thinned.frame.stats.camera_fragments, ratio);
  EXPECT_GT(differing(thinned.frame, every.frame), 0u) << "the thinned view is a different image";
}

TEST(Incremental, CameraStrandStepOutOfRangeIsRefused) {
  Live live(two_light_scene());
  for (int bad : {-1, 65}) {
    HSRenderDesc rd = hs_test::api::render_desc(kW, kH);
    rd.camera_strand_step = bad;
    HSImage image = nullptr;
    EXPECT_EQ(hsRender(live.ctx, &rd, &image), HS_ERROR_INVALID_ARGUMENT) << bad;
    EXPECT_EQ(image, nullptr);
    const char* message = nullptr;
    EXPECT_EQ(hsGetLastError(&message), HS_ERROR_INVALID_ARGUMENT);
    EXPECT_NE(std::string(message).find("camera_strand_step"), std::string::npos) << message;
  }
  StepFrame most;
  render_step(live.ctx, 64, most);  // the top of the range: more than the ball's strands / 64 drawn
  EXPECT_GT(most.frame.stats.camera_fragments, 0u);
}

// hsImageGetTimings: the frame's stages in order, the reused maps named as such; a short buffer
// gets a prefix and the full count.
TEST(Incremental, ImageTimingsNameTheFramesStages) {
  Live live(two_light_scene());
  StepFrame first, orbit;
  render_step(live.ctx, 1, first);
  for (const char* stage : {"prepare hair", "shadow 0 (dc)", "shadow 1 (dc)", "mesh gather", "meshes", "hair setup",
                            "composite"})
    EXPECT_TRUE(has_stage(first, stage)) << stage;
  live.spec.camera = camera_at(-3.0f, -5.5f, 1.5f);
  ASSERT_HS_OK(hsContextSetCamera(live.ctx, &live.spec.camera));
  render_step(live.ctx, 1, orbit);
  EXPECT_TRUE(has_stage(orbit, "shadow 0 (reused)"));
  EXPECT_TRUE(has_stage(orbit, "shadow 1 (reused)"));
  double sum = 0.0;
  for (const HSPassStats& p : orbit.timings) {
    EXPECT_GE(p.ms, 0.0) << p.name;
    EXPECT_EQ(p.geometry, 0) << p.name;
    sum += p.ms;
  }
  EXPECT_GT(sum, 0.0);

  HSRenderDesc rd = hs_test::api::render_desc(kW, kH);
  HSImage image = nullptr;
  ASSERT_HS_OK(hsRender(live.ctx, &rd, &image));
  HSPassStats two[2];
  std::memset(two, 0xAB, sizeof two);
  uint32_t count = 0;
  ASSERT_HS_OK(hsImageGetTimings(image, two, 2, &count));
  EXPECT_EQ(count, uint32_t(orbit.timings.size()));
  EXPECT_STREQ(two[0].name, orbit.timings[0].name);
  EXPECT_STREQ(two[1].name, orbit.timings[1].name);
  EXPECT_EQ(hsImageGetTimings(image, nullptr, 2, &count), HS_ERROR_INVALID_ARGUMENT) << "capacity without a buffer";
  EXPECT_EQ(hsImageGetTimings(image, two, 2, nullptr), HS_ERROR_INVALID_ARGUMENT);
  ASSERT_HS_OK(hsImageRelease(image));
  EXPECT_EQ(hsImageGetTimings(image, two, 2, &count), HS_ERROR_INVALID_ARGUMENT) << "a released image";
}

namespace {

// A frame with `oit` blending and strand step `step`, its timings' names collected.
void render_oit(HSContext ctx, const char* oit, int step, StepFrame& out) {
  HSRenderDesc rd = hs_test::api::render_desc(kW, kH);
  rd.oit = oit;
  rd.camera_strand_step = step;
  HSImage image = nullptr;
  ASSERT_HS_OK(hsRender(ctx, &rd, &image));
  out.frame.rgba.assign(size_t(kW) * kH * 4, -1.0f);
  ASSERT_HS_OK(hsImageGetChannel(image, "rgba", out.frame.rgba.data(), out.frame.rgba.size()));
  ASSERT_HS_OK(hsImageGetStats(image, &out.frame.stats));
  uint32_t count = 0;
  ASSERT_HS_OK(hsImageGetTimings(image, nullptr, 0, &count));
  out.timings.resize(count);
  ASSERT_HS_OK(hsImageGetTimings(image, out.timings.data(), count, &count));
  ASSERT_HS_OK(hsImageRelease(image));
}

void fresh_oit(const SceneSpec& s, const char* oit, int step, StepFrame& out) {
  HSContext ctx = nullptr;
  ASSERT_HS_OK(hsContextCreate("cpu", &ctx));
  setup_context(ctx);
  submit(ctx, s);
  render_oit(ctx, oit, step, out);
  hsContextRelease(ctx);
}

// The eye-space work (meshes' raster, hair setup, the eye passes) was the frame before's.
bool eye_reused(const StepFrame& f) {
  return has_stage(f, "hair setup (reused)") && has_stage(f, "meshes (reused)") &&
         has_stage(f, "eye rasterize (reused)") && has_stage(f, "eye resolve") && !has_stage(f, "hair setup");
}

}  // namespace

TEST(Incremental, LightChangesReuseTheEyeWorkAndMatchAFreshRender) {
  // A light's move, power or colour changes nothing the camera view's eye-space work depends on, so
  // the context's next frame shades the kept records again; its image must equal a fresh context's
  // bit for bit (same sums in the same order). A camera move, a coarse frame (another strand step)
  // and an opacity change are new eye work; a coarse frame in between keeps the full frame's (two
  // slots), and a hair colour change is shading only.
  for (const char* oit : {"clustered", "sorted"}) {
    SCOPED_TRACE(oit);
    Live live(two_light_scene());
    StepFrame first, moved, reference;
    render_oit(live.ctx, oit, 1, first);
    EXPECT_FALSE(eye_reused(first));
    EXPECT_TRUE(has_stage(first, "hair setup"));

    live.spec.lights[0] = point_light(2.0f, -3.0f, 3.0f);  // a light move in the viewport
    ASSERT_HS_OK(hsContextUpdateLight(live.ctx, 0, &live.spec.lights[0]));
    render_oit(live.ctx, oit, 1, moved);
    EXPECT_TRUE(eye_reused(moved));
    EXPECT_EQ(moved.frame.stats.camera_fragments, first.frame.stats.camera_fragments);
    EXPECT_GT(differing(first.frame, moved.frame), size_t(kW * kH / 20)) << "the light move is visible";
    fresh_oit(live.spec, oit, 1, reference);
    EXPECT_FALSE(eye_reused(reference));
    expect_same_pixels(moved.frame, reference.frame, "light move with reused eye work vs fresh context");

    // A coarse frame is other eye work; the full frame's stays in the other slot.
    StepFrame coarse, full;
    render_oit(live.ctx, oit, 2, coarse);
    EXPECT_FALSE(eye_reused(coarse));
    live.spec.lights[1].power *= 0.5f;
    live.spec.lights[1].color[2] = 0.3f;
    ASSERT_HS_OK(hsContextUpdateLight(live.ctx, 1, &live.spec.lights[1]));
    render_oit(live.ctx, oit, 1, full);
    EXPECT_TRUE(eye_reused(full));
    fresh_oit(live.spec, oit, 1, reference);
    expect_same_pixels(full.frame, reference.frame, "light colour change after a coarse frame vs fresh context");

    // Hair colour shades only: reused. Opacity changes the eye-space weights: new work.
    StepFrame recolored, denser;
    live.spec.hair[0].color[0] = 0.2f;
    HSHairDesc d = live.spec.hair[0].desc();
    ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 0, &d));
    render_oit(live.ctx, oit, 1, recolored);
    EXPECT_TRUE(eye_reused(recolored));
    fresh_oit(live.spec, oit, 1, reference);
    expect_same_pixels(recolored.frame, reference.frame, "hair colour change vs fresh context");
    d.opacity_scale = 0.5f;
    ASSERT_HS_OK(hsContextUpdateHair(live.ctx, 0, &d));
    render_oit(live.ctx, oit, 1, denser);
    EXPECT_FALSE(eye_reused(denser));

    StepFrame orbit;
    live.spec.camera = camera_at(-3.0f, -5.5f, 1.5f);
    ASSERT_HS_OK(hsContextSetCamera(live.ctx, &live.spec.camera));
    render_oit(live.ctx, oit, 1, orbit);
    EXPECT_FALSE(eye_reused(orbit));
  }
}
