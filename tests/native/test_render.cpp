// The camera view: shadows land where geometry says, meshes occlude in the light view, the
// eye-space clustering matches the sorted reference within a stated bound, sub-pixel coverage is
// conserved, the render EXR and the deep export round-trip, and the camera frames as Blender does.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include "camera_resolve_shared.h"
#include "core/error.h"
#include "cpu/camera_resolve_simd.h"
#include "cpu/cpu_backend.h"
#include "cpu/tile_raster_simd.h"
#include "io/exr_io.h"
#include "render/camera.h"
#include "render/hair_color.h"
#include "render/render_files.h"
#include "render/renderer.h"
#include "test_scenes.h"
#include "texel_layout_shared.h"

namespace {

using hs_test::make_sheet;

// The frames of these tests run on the CPU backend, the reference.
hs::render::RenderOutput render_cpu(const hs::Scene& scene, const hs::RenderSettings& rs, const hs::Settings& st) {
  hs::cpu::CpuBackend cpu;
  return hs::render::render(scene, rs, st, cpu);
}

std::string tmp_path(const std::string& name) {
  std::filesystem::create_directories(HS_TEST_TMP_DIR);
  return std::string(HS_TEST_TMP_DIR) + "/render_" + name;
}

// When an image comparison fails, the actual, expected and diff images go beside the test log
// (HS_TEST_TMP_DIR/image_failures) so the failure can be looked at, not only read.
void write_failure_images(const std::string& name, const hs::render::RenderOutput& actual,
                          const hs::render::RenderOutput& expected) {
  const std::string dir = std::string(HS_TEST_TMP_DIR) + "/image_failures";
  std::filesystem::create_directories(dir);
  hs::render::RenderOutput diff = actual;
  for (size_t i = 0; i < diff.rgba.size(); ++i) diff.rgba[i] = std::fabs(actual.rgba[i] - expected.rgba[i]);
  for (size_t i = 3; i < diff.rgba.size(); i += 4) diff.rgba[i] = 1.0f;
  hs::io::write_exr(dir + "/" + name + "_actual.exr", hs::render::render_image(actual, {}));
  hs::io::write_exr(dir + "/" + name + "_expected.exr", hs::render::render_image(expected, {}));
  hs::io::write_exr(dir + "/" + name + "_diff.exr", hs::render::render_image(diff, {}));
  ADD_FAILURE() << "image comparison '" << name << "' failed; actual, expected and diff EXRs are in " << dir;
}

hs::Camera ortho_camera_looking_down(float height, float scale) {
  hs::Camera c;
  c.type = hs::CameraType::Orthographic;
  c.ortho_scale = scale;
  c.camera_to_world = glm::translate(glm::mat4(1.0f), glm::vec3(0.0f, 0.0f, height));  // looks down -Z
  c.clip_start = 0.01f;
  c.clip_end = 2.0f * height + 10.0f;
  return c;
}

hs::Mesh quad(float x0, float x1, float y0, float y1, float z) {
  hs::Mesh m;
  m.positions = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

hs::SceneLight sun(const glm::vec3& direction, float power = 3.0f) {
  hs::SceneLight l;
  l.view.type = hs::LightType::Sun;
  l.view.direction = direction;
  l.shading.power = power;
  return l;
}

hs::HairObject hair_object(hs::Strands s) {
  hs::HairObject h;
  h.strands = std::move(s);
  h.material.color = glm::vec3(0.5f);
  return h;
}

// A cloud from test_scenes.h (unit ball) scaled to `size` metres; radii stay as given.
hs::Strands scaled(hs::Strands s, float size) {
  for (glm::vec3& p : s.points) p *= size;
  return s;
}

// A cloud of `strands` strands (0.6 m across) over a mesh quad that both shadows it and is
// shaded, under a sun, seen by a perspective camera from the front and above.
hs::Scene cloud_over_a_quad(int strands) {
  hs::Scene scene;
  scene.hair.push_back(hair_object(scaled(hs_test::make_cloud(strands, 10, 23, 0.002f, 0.6f), 0.3f)));
  scene.meshes.push_back(quad(-0.6f, 0.6f, -0.6f, 0.6f, -0.35f));
  scene.lights.push_back(sun(glm::normalize(glm::vec3(0.3f, 0.4f, -1.0f))));
  hs::Camera cam;
  cam.camera_to_world = glm::inverse(glm::lookAt(glm::vec3(0.2f, -1.2f, 0.5f), glm::vec3(0.0f), glm::vec3(0, 0, 1)));
  cam.clip_start = 0.1f;
  cam.clip_end = 10.0f;
  scene.camera = cam;
  scene.has_camera = true;
  return scene;
}

// Pixel column of world x under an orthographic camera of `scale` metres across `width` pixels.
int column_of(float x, float scale, int width) { return int((x / scale + 0.5f) * float(width)); }

// The CPU backend with the camera view's resolve in `mode`: Reference (every fragment through the
// maps' own lookups, what the scalar resolve is held to), Scalar (what the vectorized ones are held
// to), Fast or FastLibm.
class ResolveBackend final : public hs::Backend {
 public:
  explicit ResolveBackend(hs::cpu::CameraResolve mode) : mode_(mode) {}
  const char* name() const override { return "cpu"; }
  hs::VisibilityMap build_visibility(const hs::BuildRequest& request) override { return cpu_.build_visibility(request); }
  void camera_view(const hs::CameraFrame& frame, const std::atomic<bool>* cancel, hs::CameraImages& out) override {
    hs::cpu::camera_view(frame, cancel, out, nullptr, mode_);
  }

 private:
  hs::cpu::CameraResolve mode_;
  hs::cpu::CpuBackend cpu_;
};

hs::render::RenderOutput render_resolved(const hs::Scene& scene, const hs::RenderSettings& rs, const hs::Settings& st,
                                         hs::cpu::CameraResolve mode) {
  ResolveBackend backend(mode);
  return hs::render::render(scene, rs, st, backend);
}

template <class A>
bool same_bits(const std::vector<float, A>& a, const std::vector<float, A>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(Render, StrandShadowLandsWhereGeometrySays) {
  // A thick strand along Y at x = 0, 0.5 m above a ground plane, lit by a sun travelling at 45 degrees
  // toward +X: its shadow is the line x = +0.5 on the plane.
  hs::Scene scene;
  hs::Strands s;
  hs_test::add_strand(s, {{0.0f, -0.8f, 0.5f}, {0.0f, 0.0f, 0.5f}, {0.0f, 0.8f, 0.5f}}, 0.01f, 1.0f);
  scene.hair.push_back(hair_object(s));
  scene.meshes.push_back(quad(-1.0f, 1.0f, -1.0f, 1.0f, 0.0f));
  scene.lights.push_back(sun(glm::normalize(glm::vec3(1.0f, 0.0f, -1.0f))));
  scene.camera = ortho_camera_looking_down(3.0f, 2.0f);
  scene.has_camera = true;
  hs::RenderSettings rs;
  rs.width = rs.height = 200;
  hs::Settings st;
  st.shadow_resolution = 256;
  const hs::render::RenderOutput out = render_cpu(scene, rs, st);
  // Scan the middle row: the darkest ground pixel in visibility must sit at x = 0.5 m.
  const int row = 100, expected_col = column_of(0.5f, 2.0f, 200);
  int darkest = -1;
  float darkest_v = 2.0f;
  for (int x = 0; x < 200; ++x) {
    const size_t i = size_t(row) * 200 + size_t(x);
    if (out.hair_alpha[i] > 0.01f) continue;  // the strand itself, seen from above
    if (out.visibility[i] < darkest_v) darkest_v = out.visibility[i], darkest = x;
  }
  // 2 pixels = 2 cm: the light-view texel (~0.6 cm) plus the prefilter and bilinear lookup.
  EXPECT_NEAR(darkest, expected_col, 2);
  EXPECT_LT(darkest_v, 0.5f);  // a 2 cm opaque strand over a 1 cm pixel: well over half blocked
  // Far from the shadow line the ground is fully lit, and darker ground pixels are darker in beauty.
  const size_t lit = size_t(row) * 200 + size_t(column_of(-0.5f, 2.0f, 200));
  EXPECT_FLOAT_EQ(out.visibility[lit], 1.0f);
  EXPECT_LT(out.rgba[4 * (size_t(row) * 200 + size_t(darkest))], out.rgba[4 * lit]);
}

TEST(Render, MeshBetweenLightAndHairDarkensExactlyTheHairBehindIt) {
  // A dense sheet of hair at z = 0 and an opaque square over x in [-0.25, 0.25] at z = 0.3; the sun
  // travels straight down. Every method must give V = 0 under the square and V = 1 elsewhere on the
  // sheet (no hair lies in front of the sheet).
  hs::Strands sheet = make_sheet(0.0f, 0.5f, 0.01f, 0.002f, 0.8f, 0.5f, 11);
  hs::Mesh occluder = quad(-0.25f, 0.25f, -0.6f, 0.6f, 0.3f);
  for (hs::Method m : hs::all_methods()) {
    hs::BuildRequest req;
    req.hair = {&sheet};
    req.meshes = {&occluder};
    req.light.type = hs::LightType::Sun;
    req.light.direction = {0.0f, 0.0f, -1.0f};
    req.method = m;
    req.settings.shadow_resolution = 128;
    const hs::VisibilityMap map = hs::cpu::build_visibility(req);
    for (float x : {-0.2f, -0.1f, 0.0f, 0.15f, 0.2f})
      EXPECT_EQ(map.transmittance({x, 0.003f, 0.0f}), 0.0f) << hs::method_name(m) << " x=" << x;
    // Outside, away from the square's edge by more than the bilinear footprint (2 texels = 1.6 cm).
    for (float x : {-0.45f, -0.3f, 0.3f, 0.45f})
      EXPECT_EQ(map.transmittance({x, 0.003f, 0.0f}), 1.0f) << hs::method_name(m) << " x=" << x;
    // Hair fragments behind the mesh are dropped before any method sees them, and the receiver
    // points on the mesh itself are not shadowed by it (mesh_bias).
    EXPECT_EQ(map.transmittance({0.0f, 0.0f, 0.3f}), 1.0f) << hs::method_name(m);
  }
}

TEST(Render, RayVisibilityFlags) {
  // Cycles' visible_shadow off: the occluder is drawn but casts nothing; visible_camera off on the hair:
  // it is not drawn but still shadows the ground.
  hs::Scene scene;
  hs::Strands s;
  hs_test::add_strand(s, {{0.0f, -0.8f, 0.5f}, {0.0f, 0.8f, 0.5f}}, 0.01f, 1.0f);
  scene.hair.push_back(hair_object(s));
  scene.meshes.push_back(quad(-1.0f, 1.0f, -1.0f, 1.0f, 0.0f));
  scene.lights.push_back(sun(glm::normalize(glm::vec3(1.0f, 0.0f, -1.0f))));
  scene.camera = ortho_camera_looking_down(3.0f, 2.0f);
  scene.has_camera = true;
  hs::RenderSettings rs;
  rs.width = rs.height = 100;
  hs::Settings st;
  st.shadow_resolution = 128;
  const size_t on_strand = 50 * 100 + 50, in_shadow = 50 * 100 + size_t(column_of(0.5f, 2.0f, 100));
  const hs::render::RenderOutput both = render_cpu(scene, rs, st);
  EXPECT_GT(both.hair_alpha[on_strand], 0.3f);  // a 1-pixel-wide strand on a pixel border: about half
  EXPECT_LT(both.visibility[in_shadow], 0.5f);
  scene.hair[0].visible_camera = false;
  const hs::render::RenderOutput hidden = render_cpu(scene, rs, st);
  EXPECT_EQ(hidden.hair_alpha[on_strand], 0.0f);
  EXPECT_EQ(hidden.visibility[in_shadow], both.visibility[in_shadow]);  // the same map, the same shadow
  scene.hair[0].visible_camera = true;
  scene.hair[0].casts_shadow = false;
  const hs::render::RenderOutput no_shadow = render_cpu(scene, rs, st);
  EXPECT_GT(no_shadow.hair_alpha[on_strand], 0.3f);
  EXPECT_EQ(no_shadow.visibility[in_shadow], 1.0f);
}

TEST(Render, ClusteredOitMatchesTheSortedReference) {
  // A cloud of curly strands seen from the side, many layers deep. The sorted reference composites
  // every pixel's fragments in depth order; the eye-space clustering (K = 4) must stay within the
  // bounds below, which were set from measurement with margin (the measured values are printed).
  hs::Scene scene;
  hs::Strands cloud = scaled(hs_test::make_cloud(600, 12, 7, 0.0015f, 0.6f), 0.3f);
  scene.hair.push_back(hair_object(cloud));
  scene.lights.push_back(sun(glm::normalize(glm::vec3(0.3f, 1.0f, -0.5f))));
  hs::Camera cam;
  cam.camera_to_world = glm::inverse(glm::lookAt(glm::vec3(0.0f, -1.5f, 0.0f), glm::vec3(0.0f), glm::vec3(0, 0, 1)));
  cam.clip_start = 0.1f;
  cam.clip_end = 10.0f;
  scene.camera = cam;
  scene.has_camera = true;
  hs::RenderSettings rs;
  rs.width = 160;
  rs.height = 120;
  hs::Settings st;
  st.shadow_resolution = 256;
  rs.oit = "sorted";
  const hs::render::RenderOutput ref = render_cpu(scene, rs, st);
  rs.oit = "clustered";
  const hs::render::RenderOutput out = render_cpu(scene, rs, st);
  double sum = 0.0, worst = 0.0;
  size_t n = 0, covered = 0;
  for (size_t p = 0; p < ref.hair_alpha.size(); ++p) {
    // Total hair alpha is exact in both (it is exp of the order-independent sum of b).
    ASSERT_NEAR(out.hair_alpha[p], ref.hair_alpha[p], 1e-5f) << "pixel " << p;
    if (ref.hair_alpha[p] < 0.01f) continue;
    ++covered;
    for (int c = 0; c < 3; ++c) {
      const double e = std::fabs(double(out.rgba[4 * p + size_t(c)]) - double(ref.rgba[4 * p + size_t(c)]));
      sum += e, worst = std::max(worst, e), ++n;
    }
  }
  ASSERT_GT(covered, 2000u);  // the cloud covers a good part of the frame: the test has teeth
  const double mae = sum / double(n);
  std::printf("clustered OIT against sorted: mean |error| %.5f, max %.5f over %zu covered pixels\n", mae, worst,
              covered);
  const bool ok = mae < 0.003 && worst < 0.06;  // measured 0.0009 and 0.019 (K = 4)
  EXPECT_TRUE(ok) << "mae " << mae << ", max " << worst;
  if (!ok) write_failure_images("clustered_oit", out, ref);
}

TEST(Render, SubPixelStrandCoverageIsProportionalToWidth) {
  // One straight strand across the image under an orthographic camera, 0.1 and 0.2 pixels wide:
  // summed across a column, hair alpha equals width x opacity (the prefilter is normalised), and
  // moving the strand by sub-pixel steps does not change it (no shimmer).
  const auto column_sum = [](float width_px, float offset_px) {
    hs::Scene scene;
    const float scale = 2.0f;            // metres across 200 pixels: 1 cm per pixel
    const float y = offset_px * 0.01f;   // sub-pixel offset of the strand
    hs::Strands s;
    hs_test::add_strand(s, {{-1.5f, y, 0.0f}, {1.5f, y, 0.0f}}, 0.5f * width_px * 0.01f, 1.0f);
    scene.hair.push_back(hair_object(s));
    scene.camera = ortho_camera_looking_down(1.0f, scale);
    scene.has_camera = true;
    hs::RenderSettings rs;
    rs.width = rs.height = 200;
    const hs::render::RenderOutput out = render_cpu(scene, rs, hs::Settings{});
    double sum = 0.0;
    for (int row = 0; row < 200; ++row) sum += out.hair_alpha[size_t(row) * 200 + 100];
    return sum;
  };
  for (float offset : {0.0f, 0.25f, 0.5f, 0.75f}) {
    const double thin = column_sum(0.1f, offset), thick = column_sum(0.2f, offset);
    // 2%: sampling a sigma = 0.5 px Gaussian at unit spacing sums to its integral within
    // 2 exp(-2 pi^2 sigma^2) = 1.4% (Poisson summation), plus the 0.27% truncation at 3 sigma.
    EXPECT_NEAR(thin, 0.1, 0.002) << "offset " << offset;
    EXPECT_NEAR(thick, 0.2, 0.004) << "offset " << offset;
    // Alpha composes as 1 - prod(1 - a), so doubling the width slightly less than doubles it.
    EXPECT_NEAR(thick / thin, 2.0, 0.04) << "offset " << offset;
  }
}

TEST(Render, ExrChannelsAndAttributesRoundTrip) {
  hs::Scene scene;
  scene.hair.push_back(hair_object(make_sheet(0.0f, 0.3f, 0.01f, 0.002f, 0.7f)));
  scene.meshes.push_back(quad(-0.5f, 0.5f, -0.5f, 0.5f, -0.2f));
  scene.lights.push_back(sun(glm::normalize(glm::vec3(0.2f, 0.1f, -1.0f))));
  scene.camera = ortho_camera_looking_down(2.0f, 1.2f);
  scene.has_camera = true;
  hs::RenderSettings rs;
  rs.width = 64;
  rs.height = 48;
  hs::Settings st;
  st.shadow_resolution = 128;
  const hs::render::RenderOutput out = render_cpu(scene, rs, st);
  const std::string path = tmp_path("roundtrip.exr");
  hs::io::write_exr(path, hs::render::render_image(out, {{"hairshadow/method", std::string("dc")}, {"hairshadow/k", 4}}));
  const hs::io::FlatImage back = hs::io::read_exr(path);
  ASSERT_EQ(back.width, 64);
  ASSERT_EQ(back.height, 48);
  const auto channel = [&](const std::string& name) -> const std::vector<float>& {
    for (const auto& c : back.channels)
      if (c.name == name) return c.pixels;
    ADD_FAILURE() << "missing channel " << name;
    static const std::vector<float> none;
    return none;
  };
  // FLOAT channels are stored as 32-bit: bit-exact.
  const std::vector<float>& R = channel("R");
  const std::vector<float>& A = channel("A");
  ASSERT_EQ(R.size(), size_t(64 * 48));
  for (size_t i = 0; i < R.size(); ++i) {
    ASSERT_EQ(R[i], out.rgba[4 * i]);
    ASSERT_EQ(A[i], out.rgba[4 * i + 3]);
  }
  const auto plain = [](const hs::LargeVector<float>& v) { return std::vector<float>(v.begin(), v.end()); };
  EXPECT_EQ(channel("Z"), plain(out.depth));
  EXPECT_EQ(channel("HairAlpha"), plain(out.hair_alpha));
  EXPECT_EQ(channel("HairVisibility"), plain(out.visibility));
  bool method = false, k = false, timing = false;
  for (const auto& a : back.attributes) {
    if (a.name == "hairshadow/method") method = std::get<std::string>(a.value) == "dc";
    if (a.name == "hairshadow/k") k = std::get<int>(a.value) == 4;
    if (a.name == "hairshadow/shadow_ms") timing = std::get<double>(a.value) > 0.0;
  }
  EXPECT_TRUE(method && k && timing);
}

TEST(Render, DeepExportRoundTripsTheVisibilityFunction) {
  hs::Strands cloud = scaled(hs_test::make_cloud(200, 10, 3, 0.002f, 0.6f), 0.2f);
  hs::Mesh floor = quad(-0.5f, 0.5f, -0.5f, 0.5f, -0.35f);
  for (hs::Method m : {hs::Method::Dc, hs::Method::Exact, hs::Method::Dom, hs::Method::Uniform}) {
    hs::BuildRequest req;
    req.hair = {&cloud};
    req.meshes = {&floor};
    req.light.direction = {0.1f, 0.2f, -1.0f};
    req.method = m;
    req.settings.shadow_resolution = 32;
    const hs::VisibilityMap map = hs::cpu::build_visibility(req);
    const std::string path = tmp_path(std::string("deep_") + hs::method_name(m) + ".exr");
    hs::io::write_deep_exr(path, hs::render::deep_visibility_image(map));
    const hs::io::DeepImage back = hs::io::read_deep_exr(path);
    ASSERT_EQ(back.width, 32);
    const float near = map.view.near_z(), span = map.view.far_z() - near;
    double worst = 0.0;
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x)
        for (float s = -0.05f; s <= 1.3f; s += 0.0137f) {
          const size_t i = size_t(y) * 32 + size_t(x);
          float v = std::exp(-map.texel_optical_depth(x, y, s));
          if (s > map.opaque_depth[i]) v = 0.0f;
          const float back_v = hs::render::deep_transmittance(back, i, near + s * span);
          worst = std::max(worst, double(std::fabs(back_v - v)));
        }
    // 2e-5: alpha is stored as float and (1 - A)^f is re-derived from it; bins with large optical
    // depth are split, so no sample's alpha rounds to 1.
    EXPECT_LT(worst, 2e-5) << hs::method_name(m);
  }
}

TEST(Render, CameraFramesAsBlenderDoes) {
  // 50 mm on a 36 mm sensor, 1920 x 1080, sensor fit auto (horizontal): a point at view angle
  // tan = x/z lands at 960 + tan * 50/36 * 1920 pixels; Y is flipped (row 0 at the top).
  hs::Camera c;  // at the origin looking down -Z
  const hs::RasterProjection p = hs::render::camera_projection(c, 1920, 1080);
  float x, y;
  p.to_pixel({0.36f, 0.18f, -2.0f}, 2.0f, x, y);
  EXPECT_NEAR(x, 960.0f + 0.18f * 50.0f / 36.0f * 1920.0f, 1e-2f);
  EXPECT_NEAR(y, 540.0f - 0.09f * 50.0f / 36.0f * 1920.0f, 1e-2f);
  // Portrait image with AUTO fit: the sensor width spans the (larger) height.
  const hs::RasterProjection q = hs::render::camera_projection(c, 1080, 1920);
  q.to_pixel({0.36f, 0.0f, -2.0f}, 2.0f, x, y);
  EXPECT_NEAR(x, 540.0f + 0.18f * 50.0f / 36.0f * 1920.0f, 1e-2f);
  // Shift is in units of the fit dimension; ortho scale spans the fit dimension.
  c.shift_x = 0.1f;
  c.type = hs::CameraType::Orthographic;
  c.ortho_scale = 4.0f;
  const hs::RasterProjection o = hs::render::camera_projection(c, 1920, 1080);
  o.to_pixel({1.0f, 0.0f, -3.0f}, 3.0f, x, y);
  EXPECT_NEAR(x, 960.0f + 1.0f / 4.0f * 1920.0f - 0.1f * 1920.0f, 1e-2f);
  c.clip_start = 0.0f;
  EXPECT_THROW(hs::render::camera_projection(c, 10, 10), hs::Error);
}

TEST(Render, HairColourFollowsCyclesPrincipledHair) {
  // Direct colouring round-trips through Cycles' sigma_from_reflectance.
  const glm::vec3 c(0.6f, 0.35f, 0.2f);
  const glm::vec3 back = hs::render::reflectance_from_sigma(hs::render::sigma_from_reflectance(c, 0.3f), 0.3f);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], c[i], 1e-5f);  // float log/exp round trip
  // Melanin: more melanin is darker, redness shifts toward red, zero melanin is (nearly) white.
  hs::HairMaterial m;
  m.mode = hs::HairMaterial::Mode::Melanin;
  m.melanin = 0.0f;
  EXPECT_GT(hs::render::hair_color(m).z, 0.99f);
  m.melanin = 0.8f;
  m.melanin_redness = 0.0f;
  const glm::vec3 dark = hs::render::hair_color(m);
  m.melanin_redness = 1.0f;
  const glm::vec3 red = hs::render::hair_color(m);
  EXPECT_LT(dark.x, 0.3f);
  EXPECT_GT(red.x / red.z, dark.x / dark.z);
}

TEST(Render, RefusesEmptyScenesAndMissingCameras) {
  hs::Scene scene;
  EXPECT_THROW(render_cpu(scene, hs::RenderSettings{}, hs::Settings{}), hs::Error);
  scene.hair.push_back(hair_object(make_sheet(0.0f, 0.3f, 0.05f, 0.002f, 0.7f)));
  try {
    render_cpu(scene, hs::RenderSettings{}, hs::Settings{});
    FAIL() << "a scene without a camera must be refused";
  } catch (const hs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera"), std::string::npos) << e.what();
  }
}

TEST(Render, ScalarResolveMatchesTheReference) {
  // The scalar resolve (per-frame light terms, per-map lookups, the eye map's lookup per tile) runs
  // the same arithmetic as the reference resolve, so every image must be equal bit for bit: no
  // tolerance. Two lights (a sun and a spot, whose cone cosine the fast path derives once), hair over
  // a mesh that both shadows it and is shaded, light maps of several methods and both blending modes.
  hs::Scene scene = cloud_over_a_quad(400);
  hs::SceneLight spot;
  spot.view.type = hs::LightType::Spot;
  spot.view.position = glm::vec3(0.4f, -0.3f, 1.2f);
  spot.view.direction = -spot.view.position;  // not normalised: the shading normalises it
  spot.shading.power = 30.0f;
  spot.shading.spot_size = 1.0f;
  scene.lights.push_back(spot);
  hs::Settings st;
  st.shadow_resolution = 128;
  for (const char* method : {"dc", "dc-fused", "uniform", "dom", "exact", "dc-plus"})
    for (const char* oit : {"clustered", "sorted"}) {
      SCOPED_TRACE(std::string(method) + ", " + oit);
      hs::RenderSettings rs;
      rs.width = 96;
      rs.height = 72;
      rs.method = method;
      rs.oit = oit;
      const hs::render::RenderOutput a = render_resolved(scene, rs, st, hs::cpu::CameraResolve::Scalar);
      const hs::render::RenderOutput b = render_resolved(scene, rs, st, hs::cpu::CameraResolve::Reference);
      size_t hair = 0, shadowed = 0;
      for (size_t p = 0; p < b.hair_alpha.size(); ++p) hair += b.hair_alpha[p] > 0.01f, shadowed += b.visibility[p] < 0.9f;
      ASSERT_GT(hair, 500u);      // the cloud is in the frame
      ASSERT_GT(shadowed, 100u);  // and shadows reach it and the mesh
      EXPECT_TRUE(same_bits(a.rgba, b.rgba));
      EXPECT_TRUE(same_bits(a.depth, b.depth));
      EXPECT_TRUE(same_bits(a.hair_alpha, b.hair_alpha));
      EXPECT_TRUE(same_bits(a.visibility, b.visibility));
    }
}

// For the vectorized resolve: two hair objects (their shading gathered per lane; the second's
// roughness 0.12 gives lobe exponents of 139 and 69) over a shadowed, shaded mesh, and a light of
// every type (a sun, a spot with a smoothed edge, a point light, an area light).
hs::Scene every_light_scene() {
  hs::Scene scene = cloud_over_a_quad(300);
  hs::HairObject second = hair_object(scaled(hs_test::make_cloud(150, 8, 41, 0.002f, 0.5f), 0.2f));
  for (glm::vec3& p : second.strands.points) p += glm::vec3(0.12f, 0.05f, 0.1f);
  second.material.color = glm::vec3(0.7f, 0.45f, 0.2f);
  second.material.roughness = 0.12f;
  scene.hair.push_back(second);
  hs::SceneLight spot = hs_test::spot_at(glm::vec3(0.4f, -0.3f, 1.2f), 30.0f, 0.5f, 0.4f);  // its cone's edge crosses the hair
  spot.shading.color = glm::vec3(0.9f, 0.8f, 1.0f);
  scene.lights.push_back(spot);
  hs::SceneLight point;
  point.view.type = hs::LightType::Point;
  point.view.position = glm::vec3(-0.8f, -0.6f, 0.9f);
  point.shading.power = 20.0f;
  scene.lights.push_back(point);
  hs::SceneLight area;
  area.view.type = hs::LightType::Area;
  area.view.position = glm::vec3(0.9f, 0.5f, 0.8f);
  area.view.direction = -area.view.position;
  area.shading.power = 15.0f;
  scene.lights.push_back(area);
  return scene;
}

// The vectorized resolve's cases: light maps of methods with a vector lookup (dc, dc-fused, K 4 and
// 8, whose bins are gathered as 64-bit pairs, and K 3, one float at a time; dc-plus at its default
// K 8, q16 with front cells) and without (looked up per lane), both blending modes, and an
// orthographic camera.
struct SimdCase {
  const char* method;
  const char* oit;
  int clusters;
  bool orthographic;
};
constexpr SimdCase kSimdCases[] = {{"dc", "clustered", 4, false},       {"dc", "sorted", 8, false},
                                   {"dc-fused", "clustered", 4, true},  {"uniform", "clustered", 4, false},
                                   {"exact", "sorted", 4, false},       {"dc-plus", "clustered", 4, false},
                                   {"dc", "clustered", 3, false},       {"dc-plus", "sorted", 4, true}};

hs::render::RenderOutput render_simd_case(hs::Scene scene, const SimdCase& c, hs::cpu::CameraResolve mode) {
  if (c.orthographic) scene.camera = ortho_camera_looking_down(2.0f, 1.4f);
  hs::RenderSettings rs;
  rs.width = 96;
  rs.height = 72;
  rs.method = c.method;
  rs.oit = c.oit;
  hs::Settings st;
  st.shadow_resolution = 128;
  st.clusters = c.clusters;
  return render_resolved(scene, rs, st, mode);
}

TEST(Render, SimdResolveWithLibmMathMatchesTheScalarOne) {
  // The vectorized resolve runs each lane through the scalar resolve's operations in their order;
  // with libm's exp and pow per lane (FastLibm) nothing else differs, so on every Highway target
  // the image is the scalar resolve's bit for bit.
  const hs::Scene scene = every_light_scene();
  for (const SimdCase& c : kSimdCases) {
    const hs::render::RenderOutput scalar = render_simd_case(scene, c, hs::cpu::CameraResolve::Scalar);
    size_t hair = 0;
    for (float a : scalar.hair_alpha) hair += a > 0.01f;
    ASSERT_GT(hair, 500u) << c.method;
    // The quad's own pixels in the hair's shadow: the meshes' vector shading (shade_surfaces_simd)
    // and its lookups without opaque depths are compared too.
    size_t shadowed_mesh = 0;
    for (size_t i = 0; i < scalar.hair_alpha.size(); ++i)
      shadowed_mesh += scalar.hair_alpha[i] == 0.0f && scalar.rgba[4 * i + 3] == 1.0f && scalar.visibility[i] < 0.9f;
    ASSERT_GT(shadowed_mesh, 100u) << c.method;
    for (int64_t target : hs::cpu::simd_raster_targets()) {
      hs::cpu::force_simd_raster_target(target);
      SCOPED_TRACE(std::string(c.method) + ", " + c.oit + ", K " + std::to_string(c.clusters) +
                   (c.orthographic ? ", orthographic" : "") + ", target " + hs::cpu::resolve_simd_target_name());
      const hs::render::RenderOutput simd = render_simd_case(scene, c, hs::cpu::CameraResolve::FastLibm);
      EXPECT_TRUE(same_bits(simd.rgba, scalar.rgba));
      EXPECT_TRUE(same_bits(simd.visibility, scalar.visibility));
      EXPECT_TRUE(same_bits(simd.depth, scalar.depth));
      EXPECT_TRUE(same_bits(simd.hair_alpha, scalar.hair_alpha));
    }
    hs::cpu::force_simd_raster_target(0);
  }
}

TEST(Render, SimdResolveIsWithinItsBound) {
  // The fast resolve's exp and pow are vector forms (Highway's Exp, within 1 ulp, and
  // exp(e/2 log u) for pow(sqrt(u), e) with its Log, within 4 ulp) where the scalar one calls
  // expf and powf (within 1 ulp). Every other operation is the scalar one's, and a pixel's
  // channels are sums of non-negative terms, so each differs from the scalar image by at most a
  // relative error of the record terms':
  // - V: each tap's exp(-T) differs by at most 2 ulp (2^-22 relative), so does their weighted sum;
  // - a lobe pow(sqrt(u), e): the scalar one rounds sqrt(u) first (2^-24 relative), which moves its
  //   result by e 2^-24 relative; the vector form's error is Log's 4 ulp scaled by |ln pow| plus
  //   Exp's ulp, and pow |ln pow| <= 1/e, so at most 2^-21 of the lobe's peak;
  // with the largest exponent here e = 2 / 0.12^2 = 139: (139 + 16) 2^-24 = 9.2e-6 relative, and
  // 1e-9 absolute where a channel is near 0 (V = 1 exactly or an unlit 0). Alpha and depth do not
  // go through either: equal bit for bit.
  const hs::Scene scene = every_light_scene();
  const double e_max = 2.0 / (0.12 * 0.12);
  const double relative = (e_max + 16.0) * std::ldexp(1.0, -24);
  for (const SimdCase& c : kSimdCases) {
    const hs::render::RenderOutput scalar = render_simd_case(scene, c, hs::cpu::CameraResolve::Scalar);
    for (int64_t target : hs::cpu::simd_raster_targets()) {
      hs::cpu::force_simd_raster_target(target);
      const std::string name = hs::cpu::resolve_simd_target_name();
      SCOPED_TRACE(std::string(c.method) + ", " + c.oit + ", K " + std::to_string(c.clusters) +
                   (c.orthographic ? ", orthographic" : "") + ", target " + name);
      // (On a CPU whose best target is the portable one, Fast is the scalar resolve: resolve_simd_pays.)
      const hs::render::RenderOutput simd = render_simd_case(scene, c, hs::cpu::CameraResolve::Fast);
      double worst = 0.0, worst_abs = 0.0;
      size_t differing = 0;
      const auto compare = [&](const auto& a, const auto& b) {
        ASSERT_EQ(a.size(), b.size());
        for (size_t i = 0; i < a.size(); ++i) {
          const double d = std::fabs(double(a[i]) - double(b[i]));
          differing += d > 0.0;
          worst_abs = std::max(worst_abs, d);
          if (std::fabs(b[i]) > 1e-6) worst = std::max(worst, d / std::fabs(double(b[i])));
          EXPECT_LE(d, relative * std::fabs(double(b[i])) + 1e-9) << "value " << i << ": " << a[i] << " against " << b[i];
        }
      };
      compare(simd.rgba, scalar.rgba);
      compare(simd.visibility, scalar.visibility);
      EXPECT_TRUE(same_bits(simd.depth, scalar.depth));
      EXPECT_TRUE(same_bits(simd.hair_alpha, scalar.hair_alpha));
      std::printf("[ resolve ] %-9s %-9s K%d%s %-8s %zu values differ, max relative %.3g (bound %.3g), max |d| %.3g\n",
                  c.method, c.oit, c.clusters, c.orthographic ? " ortho" : "      ", name.c_str(), differing, worst,
                  relative, worst_abs);
    }
    hs::cpu::force_simd_raster_target(0);
  }
}

TEST(Render, SimdRecordsShadeTheSameInAnyBatch) {
  // shade_records_simd loads the records two vectors ahead of the ones it shades (prefetching their
  // light-map taps): a record's result must not depend on the others in the call, so a call over
  // every record, calls over its prefixes (every length across three vector widths, the tails
  // included) and a call per record give the same floats, on every target and with either exp. A
  // spot light's hand-filled dc map (K 4, 64^2) with opaque depths fitted to the segments, so that
  // records fall on the map, partly shadowed, off it and outside the cone.
  hs_test::Lcg lcg{777u};
  const auto next = [&] { return lcg.next(); };
  constexpr size_t kSegments = 120;
  std::vector<glm::vec3> world;
  for (size_t i = 0; i < kSegments; ++i) {
    const glm::vec3 a(0.6f * next() - 0.3f, 0.6f * next() - 0.3f, 0.3f * next());
    world.push_back(a);
    world.push_back(a + glm::vec3(0.05f * next(), 0.05f * next(), 0.05f));
  }
  const hs::SceneLight spot = hs_test::spot_at(glm::vec3(0.4f, -0.3f, 1.2f), 30.0f, 0.35f, 0.3f);  // its cone's edge crosses the segments
  constexpr int K = 4, kRes = 64;
  hs::VisibilityMap map;
  map.method = hs::Method::Dc;
  map.layers = K;
  map.resolution = kRes;
  map.view = hs::LightView::fit(spot.view, world, kRes);
  map.receiver_bias = 0.001f;
  const size_t stride = size_t(HS_BINS_STRIDE(K));
  map.texels.resize(size_t(kRes) * kRes * stride);
  map.opaque_depth.resize(size_t(kRes) * kRes);
  for (size_t texel = 0; texel < size_t(kRes) * kRes; ++texel) {
    float* t = map.texels.data() + texel * stride;
    for (int k = 0; k < K; ++k) {
      const float L = next();
      t[HS_BINS_LEFT_AT(K) + k] = L;
      t[HS_BINS_RIGHT_AT(K) + k] = L + 0.3f * next();
      t[HS_BINS_WEIGHT_AT(K) + k] = 2.0f * next();
    }
    map.opaque_depth[texel] = next() < 0.1f ? 0.5f : 2.0f;
  }
  const hs::MapLookup lookup(map);
  ASSERT_EQ(lookup.bins_k(), K);
  const hs::cpu::ResolveLight light{hs::LightTerms(spot), glm::vec3(1.0f, 0.9f, 0.8f), &lookup};
  const std::vector<uint32_t> point_object(world.size(), 0u);
  const hs::HairShading hair = hs::hair_shading(glm::vec3(0.5f, 0.35f, 0.2f), 0.3f);
  hs::cpu::ResolveShading shading;
  shading.world = world.data();
  shading.point_object = point_object.data();
  shading.hair_shading = &hair;
  shading.hair_objects = 1;
  shading.perspective = true;
  shading.eye = glm::vec3(0.0f, -2.0f, 0.5f);
  shading.view_direction = glm::normalize(-shading.eye);
  shading.lights = &light;
  shading.light_count = 1;
  std::vector<hs::cpu::ShadeRecord> records(197);
  for (hs::cpu::ShadeRecord& r : records) r = {next(), next(), 2u * uint32_t(next() * float(kSegments) * 0.999f)};
  const auto bits = [](const glm::vec4* a, const glm::vec4* b, size_t n) {
    return std::memcmp(a, b, n * sizeof(glm::vec4)) == 0;
  };
  for (int64_t target : hs::cpu::simd_raster_targets()) {
    hs::cpu::force_simd_raster_target(target);
    for (hs::cpu::ResolveMath math : {hs::cpu::ResolveMath::Libm, hs::cpu::ResolveMath::Vector}) {
      SCOPED_TRACE(std::string("target ") + hs::cpu::resolve_simd_target_name() +
                   (math == hs::cpu::ResolveMath::Libm ? ", libm" : ", vector exp"));
      std::vector<glm::vec4> all(records.size());
      hs::cpu::shade_records_simd(shading, records.data(), records.size(), all.data(), math);
      size_t lit = 0, shadowed = 0;
      for (const glm::vec4& o : all) lit += o.w == 1.0f, shadowed += o.w > 0.0f && o.w < 1.0f;
      ASSERT_GT(lit, 5u);        // off the map or outside the cone (no light: V = 1)
      ASSERT_GT(shadowed, 50u);  // the gathered taps' filtered V
      for (size_t n = 0; n <= 64 && n <= records.size(); ++n) {
        std::vector<glm::vec4> prefix(n + 1, glm::vec4(-1.0f));
        hs::cpu::shade_records_simd(shading, records.data(), n, prefix.data(), math);
        EXPECT_TRUE(bits(prefix.data(), all.data(), n)) << n << " records";
        EXPECT_EQ(prefix[n], glm::vec4(-1.0f)) << n << " records: written past the end";
      }
      for (size_t r = 0; r < records.size(); ++r) {
        glm::vec4 one;
        hs::cpu::shade_records_simd(shading, &records[r], 1, &one, math);
        EXPECT_TRUE(bits(&one, &all[r], 1)) << "record " << r;
      }
    }
  }
  hs::cpu::force_simd_raster_target(0);
}

TEST(Render, SimdEyeWeightsMatchTheLookup) {
  // eye_weights_simd, the vector eye-space half of the Fast and FastLibm resolves, against the scalar
  // one's operations: T_front must be MapLookup::optical_depth's float (the same IEEE operations per
  // bin, summed in bin order) on every target, and the weight a exp(-T_front) resolve_weight's float
  // with libm's exp per lane (Libm). With the vector Exp (within 1 ulp) the weight may differ by
  // Exp's ulp and the product's rounding: 2 ulp, 2^-22 relative. Texels mix ramps, empty bins
  // (R = L) and reversed ones (R < L: the step), depths fall on L and R exactly and outside [L, R],
  // and pixel fragment counts run across vector widths and their tails.
  hs_test::Lcg lcg{12345u};
  const auto next = [&] { return lcg.next(); };
  const float bound = std::ldexp(1.0f, -22);
  for (int K = 1; K <= 8; ++K) {
    hs::VisibilityMap map;
    map.method = K % 2 ? hs::Method::DcFused : hs::Method::Dc;
    map.layers = K;
    map.resolution = 4;
    const size_t stride = size_t(HS_BINS_STRIDE(K));
    map.texels.resize(16 * stride);
    for (size_t texel = 0; texel < 16; ++texel) {
      float* t = map.texels.data() + texel * stride;
      for (int k = 0; k < K; ++k) {
        const float L = next(), kind = next();
        t[HS_BINS_LEFT_AT(K) + k] = L;
        t[HS_BINS_RIGHT_AT(K) + k] = kind < 0.2f ? L : (kind < 0.3f ? L - 0.1f : L + 0.4f * next());
        t[HS_BINS_WEIGHT_AT(K) + k] = 3.0f * next();
      }
    }
    const hs::MapLookup lookup(map);
    ASSERT_EQ(lookup.bins_k(), K);
    for (size_t texel = 0; texel < 16; ++texel) {
      const size_t n = texel * 3;  // 0 to 45 fragments
      const float* t = map.texels.data() + texel * stride;
      std::vector<float> depth(n), a(n);
      for (size_t j = 0; j < n; ++j) {
        const float pick = next();
        const int k = int(next() * float(K)) % K;
        depth[j] = pick < 0.15f ? t[HS_BINS_LEFT_AT(K) + k]
                                : (pick < 0.3f ? t[HS_BINS_RIGHT_AT(K) + k] : 1.6f * next() - 0.2f);
        a[j] = next();
      }
      const int x = int(texel % 4), y = int(texel / 4);
      for (int64_t target : hs::cpu::simd_raster_targets()) {
        hs::cpu::force_simd_raster_target(target);
        SCOPED_TRACE("K " + std::to_string(K) + ", " + std::to_string(n) + " fragments, target " +
                     hs::cpu::resolve_simd_target_name());
        for (hs::cpu::ResolveMath math : {hs::cpu::ResolveMath::Libm, hs::cpu::ResolveMath::Vector}) {
          std::vector<float> T(n, -1.0f), w(n, -1.0f);
          hs::cpu::eye_weights_simd(t, K, depth.data(), a.data(), n, T.data(), w.data(), math);
          for (size_t j = 0; j < n; ++j) {
            const float T_ref = lookup.optical_depth(x, y, depth[j]);
            const float w_ref = hs::shading::resolve_weight(a[j], T_ref);
            EXPECT_EQ(std::memcmp(&T[j], &T_ref, sizeof(float)), 0) << j << ": " << T[j] << " against " << T_ref;
            if (math == hs::cpu::ResolveMath::Libm)
              EXPECT_EQ(std::memcmp(&w[j], &w_ref, sizeof(float)), 0) << j << ": " << w[j] << " against " << w_ref;
            else
              EXPECT_LE(std::fabs(w[j] - w_ref), bound * w_ref) << j << ": " << w[j] << " against " << w_ref;
          }
        }
      }
      hs::cpu::force_simd_raster_target(0);
    }
  }
}

TEST(Render, EyeWorkIsKeptOnlyWithinTheMemoryLimit) {
  // A context's frames (render with a MapCache) keep the camera view's shade records while they fit
  // an eighth of memory_limit_mb; a frame whose records do not fit still renders the same image (its
  // tiles shade from a per-thread buffer) but keeps nothing, so the next light move redoes the eye
  // work. Both must equal a from-scratch render bit for bit.
  hs::Scene scene = cloud_over_a_quad(3000);
  hs::RenderSettings rs;
  rs.width = 320;  // 16 MB holds its image and eye-space buffers, not its records
  rs.height = 240;
  const auto reused = [](const hs::render::RenderOutput& o) {
    bool hair_setup_reused = false;
    for (const hs::RenderTiming& t : o.timings) hair_setup_reused |= t.name == "hair setup (reused)";
    EXPECT_EQ(hair_setup_reused, o.eye_reused);
    return o.eye_reused;
  };
  for (const int limit_mb : {4096, 16}) {
    SCOPED_TRACE(limit_mb);
    hs::Settings st;
    st.shadow_resolution = 128;
    st.memory_limit_mb = limit_mb;
    hs::cpu::CpuBackend backend;
    hs::render::MapCache cache;
    const hs::render::RenderOutput first = hs::render::render(scene, rs, st, backend, nullptr, &cache);
    EXPECT_FALSE(reused(first));
    scene.lights[0].view.direction = glm::normalize(glm::vec3(-0.4f, 0.3f, -1.0f));
    const hs::render::RenderOutput moved = hs::render::render(scene, rs, st, backend, nullptr, &cache);
    const bool fits = first.camera_stats.fragments * 12 < (uint64_t(limit_mb) << 20) / 8 / 2;
    const bool over = first.camera_stats.fragments * 12 > (uint64_t(limit_mb) << 20) / 8;
    ASSERT_TRUE(fits || over) << "the test's two limits are either side of the records' size";
    EXPECT_EQ(reused(moved), fits) << first.camera_stats.fragments << " fragments";
    hs::cpu::CpuBackend fresh_backend;
    const hs::render::RenderOutput fresh = hs::render::render(scene, rs, st, fresh_backend);
    EXPECT_FALSE(reused(fresh));
    ASSERT_EQ(moved.rgba.size(), fresh.rgba.size());
    EXPECT_EQ(std::memcmp(moved.rgba.data(), fresh.rgba.data(), fresh.rgba.size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(moved.depth.data(), fresh.depth.data(), fresh.depth.size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(moved.visibility.data(), fresh.visibility.data(), fresh.visibility.size() * sizeof(float)),
              0);
    scene.lights[0].view.direction = glm::normalize(glm::vec3(0.3f, 0.4f, -1.0f));
  }
}

TEST(Render, ResolveCutoffChangesAPixelByAtMostItsBound) {
  // Stacked sheets of strands, seen from above: with exact fronts (sorted blending) and distinct
  // depths, the weights telescope, sum_j a_j exp(-T_j) = exp(-T_first) - exp(-T_total), so the weight
  // the cutoff skips is at most exp(-cutoff). The pixel is alpha x (weighted mean of the shaded
  // colours), alpha exact, so leaving out weight d changes it by d x |mean kept - mean skipped| <=
  // exp(-cutoff) x the spread of the colours. No lights: each fragment's colour is ambient x its
  // object's hair colour, two objects (front sheets, back sheets), so the spread is known.
  hs::Scene scene;
  hs::HairMaterial front, back;
  front.color = glm::vec3(0.9f, 0.1f, 0.1f);
  back.color = glm::vec3(0.1f, 0.2f, 0.9f);
  hs::Strands strands[2];
  const int n_sheets = 12;
  for (int k = 0; k < n_sheets; ++k) {
    int i = 0;
    for (float y = -0.4f; y <= 0.4f; y += 0.011f, ++i) {
      // Every strand at its own depth (1e-4 apart, far above the depth's float resolution): a
      // depth tie would share one T_front between fragments and break the telescoping sum.
      const float z = -0.05f * float(k) - 1e-4f * float(i);
      hs_test::add_strand(strands[k < 3 ? 0 : 1], {{-0.4f, y, z}, {0.4f, y, z}}, 0.008f, 0.7f);
    }
  }
  for (int o = 0; o < 2; ++o) {
    scene.hair.push_back(hair_object(strands[o]));
    scene.hair.back().material = o == 0 ? front : back;
  }
  scene.camera = ortho_camera_looking_down(2.0f, 1.0f);
  scene.has_camera = true;
  hs::RenderSettings rs;
  rs.width = 64;
  rs.height = 64;
  rs.ambient = 1.0f;
  rs.oit = "sorted";
  const glm::vec3 spread = glm::abs(hs::render::hair_color(front) - hs::render::hair_color(back)) * rs.ambient;
  hs::Settings st;
  st.shadow_resolution = 64;
  st.resolve_cutoff = 0.0f;
  const hs::render::RenderOutput all = render_cpu(scene, rs, st);
  st.resolve_cutoff = 14.0f;  // resolve_reaches's own bound: "off" is the same image bit for bit
  const hs::render::RenderOutput at14 = render_cpu(scene, rs, st);
  EXPECT_EQ(std::memcmp(all.rgba.data(), at14.rgba.data(), all.rgba.size() * sizeof(float)), 0);
  size_t deep = 0;
  for (float a : all.hair_alpha) deep += a > 1.0f - std::exp(-8.0f);
  ASSERT_GT(deep, 1500u);  // most pixels hold far more optical depth than the cutoffs below
  for (const char* oit : {"sorted", "clustered"})
    for (float cutoff : {2.0f, 4.0f, 6.0f}) {
      SCOPED_TRACE(std::string(oit) + ", cutoff " + std::to_string(cutoff));
      rs.oit = oit;
      st.resolve_cutoff = 0.0f;
      const hs::render::RenderOutput ref = render_cpu(scene, rs, st);
      st.resolve_cutoff = cutoff;
      const hs::render::RenderOutput cut = render_cpu(scene, rs, st);
      double worst_ratio = 0.0;
      for (size_t p = 0; p < ref.hair_alpha.size(); ++p) {
        ASSERT_EQ(cut.hair_alpha[p], ref.hair_alpha[p]);  // alpha and depth never depend on the cutoff
        ASSERT_EQ(cut.depth[p], ref.depth[p]);
        for (int c = 0; c < 3; ++c) {
          const double bound = std::exp(-double(cutoff)) * double(spread[c]);
          const double e = std::fabs(double(cut.rgba[4 * p + size_t(c)]) - double(ref.rgba[4 * p + size_t(c)]));
          worst_ratio = std::max(worst_ratio, e / bound);
          // 1e-5: the float sums of ~40 weights of colours <= 1 round to a few 1e-7; the margin is
          // that, not slack in the bound.
          if (rs.oit == std::string("sorted")) {
            ASSERT_LE(e, bound + 1e-5) << "pixel " << p << " channel " << c;
          }
        }
      }
      std::printf("%s, cutoff %.0f: worst pixel error %.3f x exp(-cutoff) x colour spread\n", oit, double(cutoff),
                  worst_ratio);
      EXPECT_GT(worst_ratio, 0.05);  // the cutoff skipped weight somewhere: the test has teeth
      // Clustered fronts are estimates (the cluster ramps), so the telescoping does not hold exactly;
      // on this scene the same bound held (measured, printed), asserted with margin.
      if (rs.oit == std::string("clustered")) {
        EXPECT_LE(worst_ratio, 1.5);  // measured 0.74-0.95
      }
    }
}
