// The Vulkan backend against the CPU reference on the same inputs, for every method, per texel:
// an outlier rule plus an aggregate bound on the evaluated visibility. Then its faults (no
// loader, no device, device lost, out of device memory) and its lifetime (contexts created and
// destroyed repeatedly without leaking Vulkan objects). On a machine without a Vulkan device
// (or a build without the backend) every test skips with a message; CI installs Mesa's lavapipe
// (scripts/install-deps.sh) so that they run there.
#include <gtest/gtest.h>

#if HS_HAVE_VULKAN

#include <algorithm>
#include <iterator>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "core/error.h"
#include "cpu/segment_raster.h"
#include "hairshadow.h"
#include "io/hair_files.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"
#include "backend/camera_frame.h"
#include "cpu/cpu_backend.h"
#include "render/renderer.h"
#include "select/backend_select.h"
#include "vulkan/vulkan_backend.h"
#include "vulkan/vulkan_check.h"
#include "vulkan/vulkan_device.h"
#include "vulkan/vulkan_resources.h"

namespace {

using hs::Method;
using hs::VisibilityMap;

// Maps built by the CPU backend, the camera view by `camera` (a test's own choice of backend).
class CpuMapsCameraBy final : public hs::Backend {
 public:
  using CameraView = std::function<void(const hs::CameraFrame&, const std::atomic<bool>*, hs::CameraImages&)>;
  explicit CpuMapsCameraBy(CameraView camera) : camera_(std::move(camera)) {}
  const char* name() const override { return "cpu"; }
  VisibilityMap build_visibility(const hs::BuildRequest& r) override { return hs::cpu::build_visibility(r); }
  void camera_view(const hs::CameraFrame& f, const std::atomic<bool>* c, hs::CameraImages& out) override {
    camera_(f, c, out);
  }

 private:
  CameraView camera_;
};

hs::render::RenderOutput render_on_cpu(const hs::Scene& scene, const hs::RenderSettings& rs, const hs::Settings& st) {
  hs::cpu::CpuBackend cpu;
  return hs::render::render(scene, rs, st, cpu);
}

// Sets (or, with nullptr, unsets) an environment variable for one scope and restores it after.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    const char* old = std::getenv(name);
    had_ = old != nullptr;
    if (had_) old_ = old;
    if (value)
      setenv(name, value, 1);
    else
      unsetenv(name);
  }
  ~ScopedEnv() {
    if (had_)
      setenv(name_.c_str(), old_.c_str(), 1);
    else
      unsetenv(name_.c_str());
  }

 private:
  std::string name_, old_;
  bool had_ = false;
};

// One backend for the whole suite: device creation and shader compiles are paid once.
hs::vk::VulkanBackend* shared_backend(std::string* why_not = nullptr) {
  static std::unique_ptr<hs::vk::VulkanBackend> backend;
  static std::string error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    try {
      backend = hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any);
      std::printf("[ vulkan  ] device: %s\n", backend->device_description().c_str());
    } catch (const hs::Error& e) {
      error = e.what();
    }
  }
  if (why_not) *why_not = error;
  return backend.get();
}

#define SKIP_WITHOUT_VULKAN()                                     \
  std::string why_no_vulkan;                                      \
  hs::vk::VulkanBackend* vulkan = shared_backend(&why_no_vulkan); \
  if (!vulkan) GTEST_SKIP() << "no Vulkan device (" << why_no_vulkan << "); install mesa-vulkan-drivers"

using hs_test::request;

// A ground quad under the hair (z = -1.2, facing +Z) whose opaque depth cuts some of it off.
hs::Mesh make_ground(float z) {
  hs::Mesh m;
  m.positions = {{-3, -3, z}, {3, -3, z}, {3, 3, z}, {-3, 3, z}};
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// ---------------------------------------------------------------------------------------------
// Parity rule. Both backends rasterize the same projected points (projection and binning run on
// the host, in the CPU's code) and each texel's sums are accumulated in the same order (one GPU
// invocation owns a texel and walks its tile's segments in index order), in float on both sides,
// with `precise` in the shaders so no multiply-add is fused. So the sums are not a source of
// difference; the arithmetic is. Vulkan rounds +, - and * correctly but allows 2.5 ulp for a
// division (Mesa computes a * (1 / b)) and an implementation-defined sqrt, so a fragment's t, depth
// and b can differ in the last bit (seen: 0.15% of fragment depths, by 1 ulp). That has three
// effects:
//   - T(s) moves by a few ulps of float: the tolerance 1e-4 + 1e-4 T absorbs it (sums of up to a
//     few hundred b, each within ~1e-7 relative).
//   - A fragment right at the edge of a ribbon's 3-sigma support is added or dropped (b <~ 3e-3).
//     Under dc that can also move the texel's z_min or z_max, and so its initial centres.
//   - A fragment sitting on a cluster or bin boundary changes cluster, which moves its b, and the
//     bin edges, within the texel.
// The last two are discrete and rare, so they are counted as outliers, not given a tolerance:
//   outlier:   |T_gpu(s) - T_cpu(s)| > 1e-4 + 1e-4 T_cpu(s) at one of the probe depths s. At most
//              0.5% of texels may be outliers. Measured on lavapipe: 0.18% at worst (dc, point
//              light, K = 8), none for every other method.
//   aggregate: mean |V_gpu - V_cpu| at receivers inside the hair below 1e-4 (measured <= 2.2e-7)
//              and max below 0.05 (measured <= 4.7e-4). A re-clustered texel redistributes T within
//              its depth range without changing its total, so V moves by a little; a wrong pass
//              (for example a tile the driver cut short) shows as max |dV| ~ 1.
struct Parity {
  size_t texels = 0, identical = 0, outliers = 0;
  double max_t_diff = 0.0;
  double mean_v_diff = 0.0, max_v_diff = 0.0;
};

Parity compare(const VisibilityMap& gpu, const VisibilityMap& cpu, const std::vector<glm::vec3>& receivers) {
  Parity p;
  EXPECT_EQ(gpu.method, cpu.method);
  EXPECT_EQ(gpu.resolution, cpu.resolution);
  EXPECT_EQ(gpu.layers, cpu.layers);
  EXPECT_EQ(gpu.stride, cpu.stride);
  EXPECT_EQ(gpu.texels.size(), cpu.texels.size());
  EXPECT_EQ(gpu.exact_offsets.size(), cpu.exact_offsets.size());
  // Mesh opaque depth, rasterized on the device in the CPU's arithmetic: a last-bit division may
  // move a texel on a triangle's edge in or out, so up to 0.1% of texels may differ in coverage,
  // and covered ones by 1e-6 (measured on lavapipe: identical).
  EXPECT_EQ(gpu.opaque_depth.size(), cpu.opaque_depth.size());
  if (gpu.opaque_depth.size() == cpu.opaque_depth.size() && !cpu.opaque_depth.empty()) {
    size_t differ = 0;
    for (size_t i = 0; i < cpu.opaque_depth.size(); ++i)
      differ += !(std::fabs(gpu.opaque_depth[i] - cpu.opaque_depth[i]) <= 1e-6f ||
                  gpu.opaque_depth[i] == cpu.opaque_depth[i]);
    EXPECT_LE(double(differ), 1e-3 * double(cpu.opaque_depth.size())) << "mesh opaque depth texels that differ";
  }
  if (gpu.resolution != cpu.resolution || gpu.stride != cpu.stride ||
      gpu.texels.size() != cpu.texels.size() || gpu.exact_offsets.size() != cpu.exact_offsets.size())
    return p;
  const int res = cpu.resolution;
  const float probes[] = {0.05f, 0.15f, 0.25f, 0.35f, 0.45f, 0.55f, 0.65f, 0.75f, 0.85f, 0.95f, 2.0f};
  for (int y = 0; y < res; ++y)
    for (int x = 0; x < res; ++x) {
      const size_t i = size_t(y) * size_t(res) + size_t(x);
      ++p.texels;
      bool same = true;
      if (cpu.method == Method::Exact) {
        same = cpu.exact_offsets[i] == gpu.exact_offsets[i] &&
               cpu.exact_offsets[i + 1] == gpu.exact_offsets[i + 1];
        for (uint32_t j = cpu.exact_offsets[i]; same && j < cpu.exact_offsets[i + 1]; ++j)
          same = cpu.exact_depth[j] == gpu.exact_depth[j] &&
                 cpu.exact_optical_depth[j] == gpu.exact_optical_depth[j];
      } else {
        same = std::memcmp(&cpu.texels[i * size_t(cpu.stride)], &gpu.texels[i * size_t(cpu.stride)],
                           sizeof(float) * size_t(cpu.stride)) == 0;
      }
      p.identical += same;
      bool outlier = false;
      for (float s : probes) {
        const double tc = cpu.texel_optical_depth(x, y, s), tg = gpu.texel_optical_depth(x, y, s);
        if (std::isinf(tc) || std::isinf(tg)) {  // depth maps: "behind" is infinite on both or neither
          outlier = outlier || std::isinf(tc) != std::isinf(tg);
          continue;
        }
        const double d = std::fabs(tg - tc);
        p.max_t_diff = std::max(p.max_t_diff, d);
        outlier = outlier || d > 1e-4 + 1e-4 * tc;
      }
      p.outliers += outlier;
    }
  const std::vector<float> vc = hs_test::transmittance(cpu, receivers),
                           vg = hs_test::transmittance(gpu, receivers);
  for (size_t i = 0; i < receivers.size(); ++i) {
    const double d = std::fabs(double(vg[i]) - double(vc[i]));
    p.mean_v_diff += d;
    p.max_v_diff = std::max(p.max_v_diff, d);
  }
  if (!receivers.empty()) p.mean_v_diff /= double(receivers.size());
  return p;
}

// Passes only the device has: projection and binning of the hair, and the meshes' rasterization.
bool is_device_setup_pass(const std::string& name) {
  return name == "project" || name.rfind("bin ", 0) == 0 || name == "mesh setup" ||
         name.rfind("mesh bin ", 0) == 0 || name == "mesh raster";
}

void expect_parity(const char* what, const VisibilityMap& gpu, const VisibilityMap& cpu,
                   const std::vector<glm::vec3>& receivers) {
  SCOPED_TRACE(what);
  const Parity p = compare(gpu, cpu, receivers);
  std::printf(
      "[ parity  ] %-28s %zu texels: %zu bit-identical, %zu outliers, max |dT| %.3g; "
      "mean |dV| %.3g, max |dV| %.3g\n",
      what, p.texels, p.identical, p.outliers, p.max_t_diff, p.mean_v_diff, p.max_v_diff);
  EXPECT_LE(double(p.outliers), 0.005 * double(p.texels)) << "texels whose T(s) differs beyond 1e-4 + 1e-4 T";
  EXPECT_LT(p.mean_v_diff, 1e-4);
  EXPECT_LT(p.max_v_diff, 0.05);
  // The same passes under the same names, plus the GPU's readback; the same fragment count. The
  // CPU's "setup" includes projection and binning, which the device runs as passes of their own.
  std::vector<std::string> names_cpu, names_gpu, setup_gpu;
  // The CPU's own stages: its map allocation and the one rasterization per tile the passes sweep.
  for (const hs::PassTiming& t : cpu.stats.passes)
    if (t.name != "allocate" && t.name != "rasterize") names_cpu.push_back(t.name);
  for (const hs::PassTiming& t : gpu.stats.passes)
    (is_device_setup_pass(t.name) ? setup_gpu : names_gpu).push_back(t.name);
  names_cpu.push_back("readback");
  std::vector<std::string> expected_setup = {"project", "bin count", "bin offsets", "bin fill", "bin sort"};
  if (std::find(names_cpu.begin(), names_cpu.end(), "mesh depth") != names_cpu.end())
    for (const char* name : {"mesh setup", "mesh bin count", "mesh bin offsets", "mesh bin fill", "mesh bin sort",
                             "mesh raster"})
      expected_setup.push_back(name);
  EXPECT_EQ(setup_gpu, expected_setup);
  EXPECT_EQ(names_gpu, names_cpu);
  EXPECT_EQ(gpu.stats.geometry_passes, cpu.stats.geometry_passes);
  EXPECT_EQ(gpu.stats.bytes_per_texel, cpu.stats.bytes_per_texel);
  EXPECT_NEAR(double(gpu.stats.fragments), double(cpu.stats.fragments), 1e-4 * double(cpu.stats.fragments));
  EXPECT_EQ(gpu.stats.backend, "vulkan");
  EXPECT_EQ(cpu.stats.backend, "cpu");
  double sum = 0.0;
  for (const hs::PassTiming& t : gpu.stats.passes) {
    EXPECT_GE(t.ms, 0.0) << t.name;
    sum += t.ms;
  }
  EXPECT_NEAR(gpu.stats.build_ms, sum, 1e-9 * sum + 1e-12);
  EXPECT_GT(gpu.stats.peak_bytes, 0u);
}

void check_all_methods(const char* scene, const std::vector<const hs::Strands*>& hair,
                       const std::vector<const hs::Mesh*>& meshes, const hs::Light& light, hs::Settings st,
                       const std::vector<glm::vec3>& receivers, hs::vk::VulkanBackend& vulkan) {
  for (Method m : hs::all_methods()) {
    hs::BuildRequest req = request(hair, light, st, m);
    req.meshes = meshes;
    const VisibilityMap cpu = hs::cpu::build_visibility(req);
    const VisibilityMap gpu = vulkan.build_visibility(req);
    expect_parity((std::string(scene) + " " + hs::method_name(m)).c_str(), gpu, cpu, receivers);
  }
}

// ---------------------------------------------------------------------------------------------
TEST(VulkanParity, EveryMethodOnACloudUnderASun) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(600, 16, 7, 0.004f, 0.6f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f)));
  check_all_methods("cloud/sun 128", {&cloud}, {}, light, hs_test::settings(128, 0.75f),
                    hs_test::segment_midpoints(cloud), *vulkan);
}

// A perspective light (1/z weighting, perspective-correct depth), a resolution that is not a
// multiple of the tile size (partial edge tiles), K = 8 and many uniform bins and slices.
TEST(VulkanParity, EveryMethodUnderAPointLightWithPartialTiles) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(400, 24, 11, 0.005f, 0.5f);
  const hs::Light light = hs_test::point_light(glm::vec3(0.5f, -0.4f, 4.0f));
  hs::Settings st = hs_test::settings(100, 1.0f);
  st.clusters = 8;
  st.uniform_bins = 32;
  st.osm_slices = 256;
  st.dom_layers = 6;
  st.init_scale = 0.25f;
  check_all_methods("cloud/point 100 K8", {&cloud}, {}, light, st, hs_test::segment_midpoints(cloud),
                    *vulkan);
}

// Meshes: their opaque depth (host-rasterized, uploaded) drops hair behind them in every pass.
TEST(VulkanParity, EveryMethodWithAMeshOccluder) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(300, 16, 5, 0.004f, 0.7f);
  const hs::Strands sheet = hs_test::make_sheet(-0.3f, 1.0f, 0.02f, 0.003f, 0.8f, 0.5f, 4);
  const hs::Mesh ground = make_ground(0.1f);  // through the middle of the cloud
  const hs::Light light = hs_test::sun(glm::vec3(0.0f, 0.1f, -1.0f));
  std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  for (const glm::vec3& p : hs_test::segment_midpoints(sheet)) rx.push_back(p);
  check_all_methods("cloud+sheet+mesh 64", {&cloud, &sheet}, {&ground}, light, hs_test::settings(64, 0.75f),
                    rx, *vulkan);
}

// occ, the one baseline the device builds: a sun, a point light with partial tiles and a slab
// count that does not divide the bits, and a mesh occluder; the same outlier rule and bounds.
TEST(VulkanParity, OccupancyMap) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(600, 16, 7, 0.004f, 0.6f);
  const std::vector<glm::vec3> rx = hs_test::segment_midpoints(cloud);
  const auto check = [&](const char* what, const hs::BuildRequest& req) {
    expect_parity(what, vulkan->build_visibility(req), hs::cpu::build_visibility(req), rx);
  };
  check("occ cloud/sun 128", request({&cloud}, hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))),
                                     hs_test::settings(128, 0.75f), Method::Occ));
  hs::Settings st = hs_test::settings(100, 1.0f);
  st.occ_words = 4;  // 128 bits
  st.occ_slabs = 5;
  st.occ_threshold = 0.5f;
  check("occ cloud/point 100 128/5", request({&cloud}, hs_test::point_light(glm::vec3(0.5f, -0.4f, 4.0f)), st,
                                             Method::Occ));
  const hs::Mesh ground = make_ground(0.1f);
  hs::BuildRequest req = request({&cloud}, hs_test::sun(glm::vec3(0.0f, 0.1f, -1.0f)), hs_test::settings(64, 0.75f),
                                 Method::Occ);
  req.meshes = {&ground};
  check("occ cloud+mesh 64", req);
}

// dc-plus's choices each once on the device (the defaults are in the every-method tests): uniform
// centres, the ramp with its histogram pass, fp32 storage, an odd K (a half-filled fp16 word),
// no bits, one and three Lloyd steps, 16 slices. Same tolerances as every method.
TEST(VulkanParity, DcPlusChoices) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(400, 16, 13, 0.005f, 0.6f);
  const hs::Light light = hs_test::point_light(glm::vec3(-0.3f, 0.4f, 4.0f));
  std::vector<hs::Settings> variants(6, hs_test::settings(72, 0.75f));
  variants[0].dcplus_init = 0, variants[0].dcplus_reconstruction = 0, variants[0].dcplus_storage = 0;
  variants[1].dcplus_clusters = 3, variants[1].dcplus_occupancy = 0, variants[1].dcplus_lloyd_steps = 1;
  variants[2].dcplus_clusters = 5, variants[2].dcplus_lloyd_steps = 3, variants[2].dcplus_init_slices = 16;
  variants[3].dcplus_reconstruction = 0, variants[3].dcplus_clusters = 6;
  variants[4].dcplus_occupancy = 2;  // front cells (the sqrt in dcplus_lloyd.comp and occupancy_edge in the lookup)
  variants[5].dcplus_occupancy = 2, variants[5].dcplus_storage = 0, variants[5].dcplus_reconstruction = 0;
  for (size_t i = 0; i < variants.size(); ++i) {
    const hs::BuildRequest req = request({&cloud}, light, variants[i], Method::DcPlus);
    expect_parity(("dc-plus variant " + std::to_string(i)).c_str(), vulkan->build_visibility(req),
                  hs::cpu::build_visibility(req), hs_test::segment_midpoints(cloud));
  }
}

// Discrete GPUs: device-local memory is not mapped, so uploads and readbacks go through staging
// buffers and copy commands. Forced here on a device whose memory is all host-visible.
TEST(VulkanParity, ThroughStagingBuffers) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(200, 12, 9, 0.004f, 0.6f);
  const hs::Mesh ground = make_ground(0.0f);
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.3f, 0.1f, -1.0f)));
  ScopedEnv unmapped("HS_VULKAN_FAULT", "unmapped-device-memory");
  for (Method m : {Method::Dc, Method::Exact}) {
    hs::BuildRequest req = request({&cloud}, light, hs_test::settings(48, 0.75f), m);
    req.meshes = {&ground};
    expect_parity((std::string("staging 48 ") + hs::method_name(m)).c_str(), vulkan->build_visibility(req),
                  hs::cpu::build_visibility(req), hs_test::segment_midpoints(cloud));
  }
}

// Real hair: every second strand of the Sintel groom (85,500 of its 171,000 segments) at 128^2,
// dc only, to keep the suite quick on lavapipe (every method agrees on the whole groom too), and
// the build times of both backends for the record. Skipped when the shared data is absent.
TEST(VulkanParity, SintelDc) {
  SKIP_WITHOUT_VULKAN();
  const char* override_dir = std::getenv("HS_SHARED_DATA");
  const std::filesystem::path path =
      std::filesystem::path(override_dir && *override_dir ? override_dir : HS_SHARED_DATA_DIR) / "sintel" /
      "sintel_hair.tfx";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "Sintel data not found at " << path;
  hs::io::HairLoadOptions options;
  options.up = hs::io::UpAxis::Y;
  const hs::Strands groom = hs::io::load_tfx(path.string(), options);
  hs::Strands hair;
  for (size_t k = 0; k < groom.strand_count(); k += 2) {
    const uint32_t b = groom.offsets[k], e = groom.offsets[k + 1];
    const std::vector<glm::vec3> pts(groom.points.begin() + b, groom.points.begin() + e);
    hs_test::add_strand(hair, pts, groom.radius[b], groom.opacity[b]);
  }
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.6f, -1.0f)));
  hs::Settings st;
  st.shadow_resolution = 128;
  std::vector<glm::vec3> rx = hs_test::segment_midpoints(hair);
  rx.resize(std::min<size_t>(rx.size(), 20000));
  const hs::BuildRequest req = request({&hair}, light, st, Method::Dc);
  const VisibilityMap cpu = hs::cpu::build_visibility(req);
  const VisibilityMap gpu = vulkan->build_visibility(req);
  expect_parity("half sintel 128 dc", gpu, cpu, rx);
  std::printf("[ timing  ] half sintel 128 dc: cpu %.1f ms, vulkan %.1f ms (%s)\n", cpu.stats.build_ms,
              gpu.stats.build_ms, vulkan->device_description().c_str());
}

// ---------------------------------------------------------------------------------------------
// Errors a build reports the CPU's way: bad settings, empty scenes, memory limits, cancellation.
TEST(VulkanErrors, SameRefusalsAsTheCpu) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(50, 8, 3, 0.004f, 0.6f);
  const hs::Light light = hs_test::sun(glm::vec3(0, 0, -1));
  const auto status_of = [&](const hs::BuildRequest& req) {
    try {
      vulkan->build_visibility(req);
    } catch (const hs::Error& e) {
      return e.status();
    }
    return hs::Status::Ok;
  };
  hs::Settings st = hs_test::settings(64);
  st.clusters = 9;
  EXPECT_EQ(status_of(request({&cloud}, light, st, Method::Dc)), hs::Status::InvalidArgument);
  const hs::Strands one_point = [] {
    hs::Strands s;
    hs_test::add_strand(s, {glm::vec3(0.0f)}, 0.01f, 0.5f);
    return s;
  }();
  EXPECT_EQ(status_of(request({&one_point}, light, hs_test::settings(64), Method::Dc)),
            hs::Status::InvalidArgument);
  st = hs_test::settings(4096);
  st.memory_limit_mb = 16;
  EXPECT_EQ(status_of(request({&cloud}, light, st, Method::Dc)), hs::Status::OutOfMemory);
  std::atomic<bool> cancel{true};
  hs::BuildRequest req = request({&cloud}, light, hs_test::settings(64), Method::Dc);
  req.cancel = &cancel;
  EXPECT_EQ(status_of(req), hs::Status::Cancelled);
}

// A buffer larger than the device allows (lavapipe: maxStorageBufferRange = 128 MiB) is refused
// with a message that names the buffer, before anything runs.
TEST(VulkanFaults, BufferOverTheDeviceLimitIsNamed) {
  SKIP_WITHOUT_VULKAN();
  const uint64_t range = vulkan->device().info().limits.maxStorageBufferRange;
  hs::Settings st = hs_test::settings(2048);
  st.clusters = 8;  // dc sums: 2048^2 texels x 16 floats = 256 MiB
  if (range >= uint64_t(2048) * 2048 * 16 * 4)
    GTEST_SKIP() << "this device allows storage buffers of " << (range >> 20) << " MiB";
  const hs::Strands cloud = hs_test::make_cloud(50, 8, 3, 0.004f, 0.6f);
  // A dispatch per pass allocates the sums first; a tile program keeps them in registers and
  // allocates only the map (2048^2 texels x 24 floats = 384 MiB).
  for (const bool tile_programs : {false, true}) {
    SCOPED_TRACE(tile_programs ? "tile program" : "a dispatch per pass");
    vulkan->set_tile_programs({tile_programs, 0});
    try {
      vulkan->build_visibility(request({&cloud}, hs_test::sun(glm::vec3(0, 0, -1)), st, Method::Dc));
      ADD_FAILURE() << "expected OutOfMemory";
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::OutOfMemory);
      const char* named = tile_programs && vulkan->tile_program(Method::Dc) ? "visibility map texels"
                                                                            : "cluster sums per texel";
      EXPECT_NE(std::string(e.what()).find(named), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("maxStorageBufferRange"), std::string::npos) << e.what();
    }
  }
  vulkan->set_tile_programs({});
}

TEST(VulkanFaults, OutOfDeviceMemoryNamesWhatDidNotFit) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(50, 8, 3, 0.004f, 0.6f);
  ScopedEnv fault("HS_VULKAN_FAULT", "out-of-device-memory:segment tile lists");
  try {
    vulkan->build_visibility(
        request({&cloud}, hs_test::sun(glm::vec3(0, 0, -1)), hs_test::settings(64), Method::Dc));
    FAIL() << "expected OutOfMemory";
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::OutOfMemory);
    EXPECT_NE(std::string(e.what()).find("out of device memory allocating segment tile lists"),
              std::string::npos)
        << e.what();
  }
}

// A missing loader and a loader without drivers are errors saying so, for "vulkan"; "auto" and
// the C API carry on with the CPU.
TEST(VulkanFaults, NoLoaderIsAClearErrorAndAutoUsesTheCpu) {
  {
    ScopedEnv loader("HS_VULKAN_LOADER", "/nonexistent/libvulkan.so.1");
    try {
      hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any);
      FAIL() << "expected Unsupported";
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::Unsupported);
      EXPECT_NE(std::string(e.what()).find("loader /nonexistent/libvulkan.so.1 could not be opened"),
                std::string::npos)
          << e.what();
    }
    HSContext ctx = nullptr;
    EXPECT_EQ(hsContextCreate("vulkan", &ctx), HS_ERROR_UNSUPPORTED);
    const char* message = nullptr;
    EXPECT_EQ(hsGetLastError(&message), HS_ERROR_UNSUPPORTED);
    EXPECT_NE(std::string(message).find("loader"), std::string::npos) << message;
    ASSERT_EQ(hsContextCreate("auto", &ctx), HS_OK);
    const char* backend = nullptr;
    ASSERT_EQ(hsContextGetBackend(ctx, &backend), HS_OK);
    EXPECT_STREQ(backend, "cpu");
    EXPECT_EQ(hsContextRelease(ctx), HS_OK);
  }
  {
    ScopedEnv loader("HS_VULKAN_LOADER", nullptr);
    ScopedEnv icd("VK_ICD_FILENAMES", "/nonexistent/icd.json");
    ScopedEnv icd2("VK_DRIVER_FILES", "/nonexistent/icd.json");
    try {
      hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any);
      FAIL() << "expected Unsupported";
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::Unsupported);
      const std::string m = e.what();  // (or no loader at all, on a machine without one)
      EXPECT_TRUE(m.find("no driver") != std::string::npos || m.find("no device") != std::string::npos ||
                  m.find("loader") != std::string::npos)
          << m;
    }
  }
}

// A device lost during a build: the C API redoes it on the CPU, says so on stderr, and the
// context stays on the CPU. The backend itself reports DeviceLostError.
TEST(VulkanFaults, DeviceLostFallsBackToTheCpu) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(80, 8, 3, 0.004f, 0.6f);
  {
    ScopedEnv fault("HS_VULKAN_FAULT", "device-lost");
    EXPECT_THROW(vulkan->build_visibility(request({&cloud}, hs_test::sun(glm::vec3(0, 0, -1)),
                                                  hs_test::settings(32), Method::Depth)),
                 hs::DeviceLostError);
  }
  HSContext ctx = nullptr;
  ASSERT_EQ(hsContextCreate("vulkan", &ctx), HS_OK);
  const char* backend = nullptr;
  ASSERT_EQ(hsContextGetBackend(ctx, &backend), HS_OK);
  EXPECT_STREQ(backend, "vulkan");
  HSHairDesc hair;
  std::memset(&hair, 0, sizeof hair);
  hair.points = {cloud.points.data(), sizeof(glm::vec3), cloud.points.size(), HS_FORMAT_FLOAT3, 0};
  hair.strand_offsets = {cloud.offsets.data(), sizeof(uint32_t), cloud.offsets.size(), HS_FORMAT_UINT32, 0};
  hair.default_radius = 0.004f;
  hair.default_opacity = 0.6f;
  ASSERT_EQ(hsContextAddHair(ctx, &hair, nullptr), HS_OK);
  HSLightDesc light;
  std::memset(&light, 0, sizeof light);
  light.type = HS_LIGHT_SUN;
  light.direction[2] = -1.0f;
  ASSERT_EQ(hsContextAddLight(ctx, &light, nullptr), HS_OK);
  ASSERT_EQ(hsContextSetInt(ctx, "shadow_resolution", 32), HS_OK);
  HSVisibility vis = nullptr;
  HSStats stats;
  ASSERT_EQ(hsBuildVisibility(ctx, 0, "dc", &vis), HS_OK);
  ASSERT_EQ(hsVisibilityGetStats(vis, &stats), HS_OK);
  EXPECT_STREQ(stats.backend, "vulkan");
  EXPECT_EQ(hsVisibilityRelease(vis), HS_OK);
  {
    ScopedEnv fault("HS_VULKAN_FAULT", "device-lost");
    ASSERT_EQ(hsBuildVisibility(ctx, 0, "dc", &vis), HS_OK);
  }
  ASSERT_EQ(hsVisibilityGetStats(vis, &stats), HS_OK);
  EXPECT_STREQ(stats.backend, "cpu");
  EXPECT_EQ(stats.geometry_passes, 4);
  ASSERT_EQ(hsContextGetBackend(ctx, &backend), HS_OK);
  EXPECT_STREQ(backend, "cpu");
  EXPECT_EQ(hsVisibilityRelease(vis), HS_OK);
  EXPECT_EQ(hsContextRelease(ctx), HS_OK);
}

// ---------------------------------------------------------------------------------------------
// Lifetime: 100 backends (instance + device + pipeline layout) created and destroyed, a few of
// them building, leave no wrapped Vulkan object alive and no file descriptor open; the same
// through the C API does not grow the process.
size_t open_fds() {
  size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator("/proc/self/fd")) (void)e, ++n;
  return n;
}

size_t resident_kib() {
  std::ifstream statm("/proc/self/statm");
  size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * size_t(sysconf(_SC_PAGESIZE)) / 1024;
}

TEST(VulkanLifetime, HundredContextsWithoutLeaks) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(40, 8, 3, 0.004f, 0.6f);
  const hs::BuildRequest req =
      request({&cloud}, hs_test::sun(glm::vec3(0, 0, -1)), hs_test::settings(32), Method::Depth);
  const int64_t live0 = hs::vk::live_objects();
  const size_t fds0 = open_fds();
  for (int i = 0; i < 100; ++i) {
    std::unique_ptr<hs::vk::VulkanBackend> b = hs::vk::VulkanBackend::create(hs::vk::DeviceChoice::Any);
    if (i % 25 == 0) {
      EXPECT_EQ(b->build_visibility(req).stats.backend, "vulkan");
    }
  }
  EXPECT_EQ(hs::vk::live_objects(), live0);
  EXPECT_LE(open_fds(), fds0);

  // Through the C API: warm up (the driver's one-time allocations), then 100 more may not grow
  // the resident set by more than 8 MiB (a leaked device costs lavapipe several MiB each).
  for (int i = 0; i < 5; ++i) {
    HSContext ctx = nullptr;
    ASSERT_EQ(hsContextCreate("vulkan", &ctx), HS_OK);
    ASSERT_EQ(hsContextRelease(ctx), HS_OK);
  }
  const size_t rss0 = resident_kib();
  for (int i = 0; i < 100; ++i) {
    HSContext ctx = nullptr;
    ASSERT_EQ(hsContextCreate("vulkan", &ctx), HS_OK);
    ASSERT_EQ(hsContextRelease(ctx), HS_OK);
  }
  const size_t rss1 = resident_kib();
  std::printf("[ leaks   ] resident set %zu -> %zu KiB over 100 C-API contexts\n", rss0, rss1);
  EXPECT_LT(rss1, rss0 + 8 * 1024);
  EXPECT_LE(open_fds(), fds0);
}

// ---------------------------------------------------------------------------------------------
// Projection and binning on the device (bin_*.comp) against cpu::SegmentRaster on the same inputs.
// The projection mirrors the CPU's arithmetic with no fused multiply-add; what Vulkan leaves open
// is the last bit of a division (2.5 ulp) and of sqrt. So points must agree to 1e-5 relative;
// under a sun, whose projection divides only for the depth, the lists must be the CPU's exactly
// (same tiles per segment, ascending after the sort); under a point light a last-bit 1/z may move a
// segment's reach across a tile border, so at most 0.1% of entries may differ. Measured on
// lavapipe: bit-identical points and identical lists in all three cases.
void expect_same_binning(const char* what, const std::vector<const hs::Strands*>& hair, const hs::LightView& view,
                         const hs::Settings& st, hs::vk::VulkanBackend& vulkan, bool exact_lists) {
  SCOPED_TRACE(what);
  const hs::cpu::SegmentRaster cpu(hair, view, st, uint64_t(1) << 32);
  const hs::vk::VulkanBackend::BinnedLists gpu = vulkan.bin_light_view(hair, view, st);
  ASSERT_EQ(gpu.points.size(), cpu.points().size());
  double worst = 0.0;
  for (size_t i = 0; i < gpu.points.size(); ++i) {
    const hs::gpu::GpuPoint &g = gpu.points[i], &c = cpu.points()[i];
    const float d[6] = {g.x - c.x, g.y - c.y, g.depth - c.depth, g.inv_z - c.inv_z, g.width - c.width,
                        g.opacity - c.opacity};
    const float scale[6] = {std::fabs(c.x) + 1.0f, std::fabs(c.y) + 1.0f, 1.0f, std::fabs(c.inv_z) + 1.0f,
                            std::fabs(c.width) + 1e-3f, 1.0f};
    for (int k = 0; k < 6; ++k) worst = std::max(worst, double(std::fabs(d[k]) / scale[k]));
  }
  EXPECT_LT(worst, 1e-5) << "largest relative difference of a projected point";
  ASSERT_EQ(gpu.tile_offsets.size(), cpu.tile_offsets().size());
  size_t differing = 0;
  if (exact_lists) {
    EXPECT_EQ(gpu.tile_offsets, cpu.tile_offsets());
    EXPECT_EQ(gpu.tile_segments, std::vector<uint32_t>(cpu.tile_segments().begin(), cpu.tile_segments().end()));
  } else {
    for (uint32_t t = 0; t + 1 < gpu.tile_offsets.size(); ++t) {
      const std::vector<uint32_t> a(gpu.tile_segments.begin() + gpu.tile_offsets[t],
                                    gpu.tile_segments.begin() + gpu.tile_offsets[t + 1]);
      const std::vector<uint32_t> b(cpu.tile_segments().begin() + cpu.tile_offsets()[t],
                                    cpu.tile_segments().begin() + cpu.tile_offsets()[t + 1]);
      EXPECT_TRUE(std::is_sorted(a.begin(), a.end())) << "tile " << t;
      std::vector<uint32_t> sym;
      std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(sym));
      differing += sym.size();
    }
    EXPECT_LE(double(differing), 1e-3 * double(cpu.tile_entries()));
  }
  std::printf("[ binning ] %-28s %zu points (max rel. diff %.3g), %zu entries, %zu differing\n", what,
              gpu.points.size(), worst, gpu.tile_segments.size(), differing);
}

TEST(VulkanBinning, SameListsAsTheCpu) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(500, 16, 13, 0.004f, 0.6f);
  const hs::Strands sheet = hs_test::make_sheet(-0.3f, 1.0f, 0.02f, 0.003f, 0.8f, 0.5f, 4);
  const std::vector<const hs::Strands*> hair = {&cloud, &sheet};
  std::vector<glm::vec3> points = cloud.points;
  points.insert(points.end(), sheet.points.begin(), sheet.points.end());
  hs::Settings st = hs_test::settings(100, 0.75f);  // partial edge tiles
  const hs::LightView sun = hs::LightView::fit(hs_test::sun(glm::normalize(glm::vec3(0.2f, 0.3f, -1.0f))), points, 100);
  expect_same_binning("sun 100", hair, sun, st, *vulkan, true);
  // A long list per tile (coarse map, wide kernel): the sort's in-place path (> 4096 entries).
  st.kernel_width = 4.0f;
  const hs::LightView coarse = hs::LightView::fit(hs_test::sun(glm::vec3(0.0f, 0.0f, -1.0f)), points, 24);
  expect_same_binning("sun 24, kernel 4", hair, coarse, st, *vulkan, true);
  st.kernel_width = 1.0f;
  const hs::LightView point = hs::LightView::fit(hs_test::point_light(glm::vec3(0.5f, -0.4f, 4.0f)), points, 128);
  expect_same_binning("point 128", hair, point, st, *vulkan, false);
}

// ---------------------------------------------------------------------------------------------
// The camera view: the CPU backend's camera view against VulkanBackend::camera_view on the same
// frame (the same light maps, built on the CPU, so only the camera passes differ), per pixel and
// per channel (RGBA, Z, HairAlpha, HairVisibility).
//
// Parity rule. The eye-space passes are the light views' shaders, so they differ from the CPU as
// the parity rule above says (a last-bit division moving an edge fragment or a fragment across a
// cluster boundary). The resolve then adds the GPU's exp, pow, sqrt and normalize, which Vulkan
// allows a few ulp (exp: 3 + 2|x| ulp), and multiply-adds the driver may fuse in the shading
// (camera_shading.glsl marks only the lookup arithmetic precise). Shading is smooth in those, so:
//   outlier:   a pixel where any channel differs by more than 1e-3 + 1e-3 |v| (Z: 1e-4 relative,
//              it is a distance in metres). At most 0.5% of covered pixels may be outliers.
//              Measured on lavapipe: 0.13% at worst (clustered, K = 4), none under sorted OIT.
//   aggregate: mean |d| over covered channel values below 1e-4, max below 0.05 (a pixel's clusters
//              re-formed by one moved fragment shift its colour by a few 1e-3; a wrong pass, such
//              as a tile cut short, shows as differences near 1). Measured: mean <= 2.8e-6, max
//              <= 0.0096 (clustered); sorted: mean 3.4e-8, max 1.5e-6.
struct ImageParity {
  size_t pixels = 0, covered = 0, outliers = 0;
  double mean = 0.0, max = 0.0;
};

ImageParity compare_images(const hs::render::RenderOutput& gpu, const hs::render::RenderOutput& cpu) {
  ImageParity p;
  EXPECT_EQ(gpu.width, cpu.width);
  EXPECT_EQ(gpu.height, cpu.height);
  EXPECT_EQ(gpu.rgba.size(), cpu.rgba.size());
  EXPECT_EQ(gpu.depth.size(), cpu.depth.size());
  if (gpu.rgba.size() != cpu.rgba.size() || gpu.depth.size() != cpu.depth.size()) return p;
  size_t values = 0;
  for (size_t i = 0; i < cpu.depth.size(); ++i) {
    ++p.pixels;
    if (cpu.rgba[4 * i + 3] <= 0.0f && gpu.rgba[4 * i + 3] <= 0.0f) continue;  // background
    ++p.covered;
    bool outlier = false;
    const auto check = [&](double g, double c, double tolerance) {
      const double d = std::fabs(g - c);
      p.mean += d, ++values;
      p.max = std::max(p.max, d);
      outlier = outlier || !(d <= tolerance);
    };
    for (int k = 0; k < 4; ++k) {
      const double c = cpu.rgba[4 * i + k];
      check(gpu.rgba[4 * i + k], c, 1e-3 + 1e-3 * std::fabs(c));
    }
    check(gpu.hair_alpha[i], cpu.hair_alpha[i], 1e-3 + 1e-3 * cpu.hair_alpha[i]);
    check(gpu.visibility[i], cpu.visibility[i], 1e-3 + 1e-3 * cpu.visibility[i]);
    const double zc = cpu.depth[i], zg = gpu.depth[i];
    outlier = outlier || !(std::fabs(zg - zc) <= 1e-4 * std::fabs(zc) + 1e-6);
    p.outliers += outlier;
  }
  if (values) p.mean /= double(values);
  return p;
}

// Renders `scene` twice with CPU-built maps: camera passes on the CPU, then on the device.
void expect_camera_parity(const char* what, const hs::Scene& scene, const hs::RenderSettings& rs,
                          const hs::Settings& st, hs::vk::VulkanBackend& vulkan) {
  SCOPED_TRACE(what);
  const hs::render::RenderOutput cpu = render_on_cpu(scene, rs, st);
  CpuMapsCameraBy camera_on_device(
      [&](const hs::CameraFrame& f, const std::atomic<bool>* c, hs::CameraImages& out) { vulkan.camera_view(f, c, out); });
  const hs::render::RenderOutput gpu = hs::render::render(scene, rs, st, camera_on_device);
  EXPECT_EQ(cpu.camera_backend, "cpu");
  EXPECT_EQ(gpu.camera_backend, "vulkan");
  const ImageParity p = compare_images(gpu, cpu);
  std::printf("[ camera  ] %-34s %zu px, %zu covered: %zu outliers; mean |d| %.3g, max |d| %.3g\n", what, p.pixels,
              p.covered, p.outliers, p.mean, p.max);
  EXPECT_GT(p.covered, p.pixels / 20) << "the scene should cover part of the image";
  EXPECT_LE(double(p.outliers), 0.005 * double(p.covered));
  EXPECT_LT(p.mean, 1e-4);
  EXPECT_LT(p.max, 0.05);
  // The eye-space passes under the CPU's names, the same fragments, plus the device's readback.
  // Without hair in view the CPU runs no eye-space pass; the device still runs "resolve" (it
  // shades and composites the meshes).
  std::vector<std::string> names_cpu, names_gpu;
  for (const hs::PassTiming& t : cpu.camera_stats.passes)
    if (t.name != "allocate" && t.name != "rasterize") names_cpu.push_back(t.name);
  for (const hs::PassTiming& t : gpu.camera_stats.passes)
    if (!is_device_setup_pass(t.name)) names_gpu.push_back(t.name);
  if (names_cpu.empty()) names_cpu.push_back("resolve");
  names_cpu.push_back("readback");
  EXPECT_EQ(names_gpu, names_cpu);
  EXPECT_NEAR(double(gpu.camera_stats.fragments), double(cpu.camera_stats.fragments),
              1e-4 * double(cpu.camera_stats.fragments) + 0.5);
}

hs::HairObject camera_hair(hs::Strands s, const glm::vec3& color, float roughness) {
  hs::HairObject h;
  h.strands = std::move(s);
  h.material.color = color;
  h.material.roughness = roughness;
  return h;
}

hs::SceneLight scene_light(hs::LightType type, const glm::vec3& position, const glm::vec3& direction, float power,
                           const glm::vec3& color) {
  hs::SceneLight l;
  l.view.type = type;
  l.view.position = position;
  l.view.direction = direction;
  l.shading.power = power;
  l.shading.color = color;
  return l;
}

// Two hair objects (different colours and roughness) over a ground mesh with smooth normals,
// seen by a perspective camera; a sun and a spot light, both shadowing.
hs::Scene camera_scene() {
  hs::Scene scene;
  hs::Strands a = hs_test::make_cloud(300, 12, 7, 0.004f, 0.6f);
  hs::Strands b = hs_test::make_cloud(200, 10, 8, 0.003f, 0.8f);
  for (glm::vec3& p : b.points) p = 0.6f * p + glm::vec3(0.5f, 0.2f, 0.3f);
  scene.hair.push_back(camera_hair(std::move(a), {0.55f, 0.35f, 0.2f}, 0.3f));
  scene.hair.push_back(camera_hair(std::move(b), {0.2f, 0.3f, 0.6f}, 0.15f));
  hs::Mesh ground = make_ground(-1.1f);
  ground.normals.assign(4, glm::vec3(0.0f, 0.0f, 1.0f));
  ground.color = {0.7f, 0.6f, 0.5f};
  scene.meshes.push_back(ground);
  scene.lights.push_back(scene_light(hs::LightType::Sun, {}, glm::normalize(glm::vec3(0.4f, 0.3f, -1.0f)), 3.0f,
                                     {1.0f, 0.95f, 0.9f}));
  hs::SceneLight spot = scene_light(hs::LightType::Spot, {-2.0f, -1.0f, 3.0f},
                                    glm::normalize(glm::vec3(2.0f, 1.0f, -3.2f)), 300.0f, {0.8f, 0.9f, 1.0f});
  spot.shading.spot_size = 0.9f;
  spot.shading.spot_blend = 0.3f;
  scene.lights.push_back(spot);
  hs::Camera cam;
  cam.camera_to_world =
      glm::inverse(glm::lookAt(glm::vec3(0.8f, -3.2f, 1.2f), glm::vec3(0.0f, 0.0f, -0.3f), glm::vec3(0, 0, 1)));
  cam.clip_start = 0.1f;
  cam.clip_end = 20.0f;
  scene.camera = cam;
  scene.has_camera = true;
  return scene;
}

TEST(VulkanCamera, ClusteredAndSortedOitWithMeshesAndTwoLights) {
  SKIP_WITHOUT_VULKAN();
  const hs::Scene scene = camera_scene();
  hs::RenderSettings rs;
  rs.width = 150;  // not a multiple of the tile size: partial edge tiles
  rs.height = 100;
  hs::Settings st;
  st.shadow_resolution = 128;
  rs.oit = "clustered";
  expect_camera_parity("clustered K4, dc shadows", scene, rs, st, *vulkan);
  rs.oit = "sorted";
  expect_camera_parity("sorted, dc shadows", scene, rs, st, *vulkan);
  // A cutoff that skips much (this sparse cloud's pixels rarely reach an eye optical depth of 1;
  // past 0.25 a fragment weighs up to exp(-0.25) = 0.78): the device must skip what the CPU skips,
  // or the pixels behind the first fragments differ by far more than the parity rule allows.
  hs::Settings cut = st;
  cut.resolve_cutoff = 0.25f;
  expect_camera_parity("sorted, resolve cutoff 0.25", scene, rs, cut, *vulkan);
  rs.oit = "clustered";
  rs.oit_clusters = 8;
  rs.camera_filter = 0.8f;
  expect_camera_parity("clustered K8, filter 0.8", scene, rs, st, *vulkan);
}

// Each shadow method's lookup in the resolve (camera_shading.glsl mirrors VisibilityMap).
TEST(VulkanCamera, EveryShadowMethodsLookup) {
  SKIP_WITHOUT_VULKAN();
  hs::Scene scene = camera_scene();
  scene.lights[1] = scene_light(hs::LightType::Point, {1.5f, -1.5f, 3.5f}, {0, 0, -1}, 400.0f, {1.0f, 1.0f, 1.0f});
  hs::RenderSettings rs;
  rs.width = 64;
  rs.height = 48;
  hs::Settings st;
  st.shadow_resolution = 64;
  st.osm_slices = 12;  // osm's lookup loops over its slices: few, to stay within llvmpipe's loop limit
  for (hs::Method m : hs::all_methods()) {
    rs.method = hs::method_name(m);
    expect_camera_parity((std::string("shadows ") + hs::method_name(m)).c_str(), scene, rs, st, *vulkan);
  }
}

// No hair in the camera (meshes only, hair still shadowing), an area light, an orthographic camera.
TEST(VulkanCamera, MeshesOnlyAndOrthographic) {
  SKIP_WITHOUT_VULKAN();
  hs::Scene scene = camera_scene();
  scene.lights[1] = scene_light(hs::LightType::Area, {0.0f, -2.0f, 3.0f}, glm::normalize(glm::vec3(0, 0.5f, -1)),
                                200.0f, {1.0f, 0.9f, 0.8f});
  hs::RenderSettings rs;
  rs.width = 80;
  rs.height = 60;
  hs::Settings st;
  st.shadow_resolution = 64;
  for (hs::HairObject& h : scene.hair) h.visible_camera = false;
  expect_camera_parity("meshes only (hair casts)", scene, rs, st, *vulkan);
  for (hs::HairObject& h : scene.hair) h.visible_camera = true;
  hs::Camera& cam = scene.camera;
  cam.type = hs::CameraType::Orthographic;
  cam.ortho_scale = 3.5f;
  expect_camera_parity("orthographic camera", scene, rs, st, *vulkan);
}

// Blending by a method the device's resolve does not read (the C API accepts any method as `oit`)
// is refused by the device and done by the CPU, through the selected backend, with the same image.
TEST(VulkanCamera, OtherBlendingMethodsRunOnTheCpu) {
  SKIP_WITHOUT_VULKAN();
  const hs::Scene scene = camera_scene();
  hs::RenderSettings rs;
  rs.width = 40, rs.height = 30;
  rs.oit = "uniform";
  hs::Settings st;
  st.shadow_resolution = 48;
  const std::unique_ptr<hs::Backend> gpu_backend = hs::create_backend("vulkan"), cpu_backend = hs::create_backend("cpu");
  const hs::render::RenderOutput gpu = hs::render::render(scene, rs, st, *gpu_backend);
  const hs::render::RenderOutput cpu = hs::render::render(scene, rs, st, *cpu_backend);
  EXPECT_EQ(gpu.camera_backend, "cpu");
  const ImageParity p = compare_images(gpu, cpu);  // maps from the device, camera view on the CPU
  EXPECT_LE(double(p.outliers), 0.005 * double(p.covered));
  EXPECT_LT(p.mean, 1e-4);
}

// A whole frame on the Vulkan backend (maps built on the device too) through the selected backend, as the
// CLI and the C API run it, against the CPU backend: the same bounds.
TEST(VulkanCamera, WholeFrameThroughTheBackend) {
  SKIP_WITHOUT_VULKAN();
  const hs::Scene scene = camera_scene();
  hs::RenderSettings rs;
  rs.width = 96;
  rs.height = 64;
  hs::Settings st;
  st.shadow_resolution = 96;
  const std::unique_ptr<hs::Backend> gpu_backend = hs::create_backend("vulkan"), cpu_backend = hs::create_backend("cpu");
  for (const char* method : {"dc", "exact"}) {  // texel maps and exact's lists, kept on the device
    SCOPED_TRACE(method);
    rs.method = method;
    const hs::render::RenderOutput gpu = hs::render::render(scene, rs, st, *gpu_backend);
    const hs::render::RenderOutput cpu = hs::render::render(scene, rs, st, *cpu_backend);
    EXPECT_EQ(gpu.camera_backend, "vulkan");
    ASSERT_EQ(gpu.shadow_stats.size(), 2u);
    EXPECT_EQ(gpu.shadow_stats[0].backend, "vulkan");
    // The maps built in the frame were copied on the device, not uploaded again.
    EXPECT_TRUE(std::any_of(gpu.timings.begin(), gpu.timings.end(),
                            [](const hs::render::RenderTiming& t) { return t.name == "light maps (device copy)"; }));
    const ImageParity p = compare_images(gpu, cpu);
    std::printf("[ camera  ] %-34s %zu px, %zu covered: %zu outliers; mean |d| %.3g, max |d| %.3g\n",
                (std::string("whole frame, ") + method + " maps on the device").c_str(), p.pixels, p.covered,
                p.outliers, p.mean, p.max);
    EXPECT_LE(double(p.outliers), 0.005 * double(p.covered));
    EXPECT_LT(p.mean, 1e-4);
    EXPECT_LT(p.max, 0.05);
  }
}

// A driver that ends shader loops early (llvmpipe's limit) leaves a pass short; the shaders count
// the segments they walked, and the host refuses such a pass instead of returning what it made.
// In a frame the camera view then runs on the CPU.
TEST(VulkanFaults, LoopsEndedEarlyAreRefused) {
  SKIP_WITHOUT_VULKAN();
  const hs::Strands cloud = hs_test::make_cloud(100, 8, 3, 0.004f, 0.6f);
  const hs::BuildRequest req = request({&cloud}, hs_test::sun(glm::vec3(0, 0, -1)), hs_test::settings(32), Method::Dc);
  {
    ScopedEnv cut("HS_VULKAN_FAULT", "loops-cut");
    try {
      vulkan->build_visibility(req);
      ADD_FAILURE() << "expected Unsupported";
    } catch (const hs::Error& e) {
      EXPECT_EQ(e.status(), hs::Status::Unsupported);
      EXPECT_NE(std::string(e.what()).find("ended the loops"), std::string::npos) << e.what();
    }
    hs::Scene scene = camera_scene();
    hs::RenderSettings rs;
    rs.width = 32, rs.height = 24;
    hs::Settings st;
    st.shadow_resolution = 32;
    CpuMapsCameraBy camera_refused([&](const hs::CameraFrame& f, const std::atomic<bool>* c, hs::CameraImages& o) {
      try {
        vulkan->camera_view(f, c, o);
        ADD_FAILURE() << "expected Unsupported from the camera passes";
      } catch (const hs::Error& e) {
        EXPECT_EQ(e.status(), hs::Status::Unsupported) << e.what();
        hs::cpu::camera_view(f, c, o);
      }
    });
    const hs::render::RenderOutput out = hs::render::render(scene, rs, st, camera_refused);
    EXPECT_EQ(out.camera_backend, "cpu");
  }
  EXPECT_NO_THROW(vulkan->build_visibility(req));  // and the backend is fine afterwards
}

}  // namespace

#else  // !HS_HAVE_VULKAN

TEST(VulkanParity, Skipped) { GTEST_SKIP() << "built without the Vulkan backend (HS_ENABLE_VULKAN=OFF)"; }

#endif

// ---------------------------------------------------------------------------------------------
// Backend selection by name (select/backend_select.h), in builds with and without Vulkan.
#include "select/backend_select.h"
#include "test_scenes.h"

TEST(VulkanBackendChoice, ByName) {
  EXPECT_STREQ(hs::create_backend("cpu")->name(), "cpu");
  try {
    hs::create_backend("metal");
    ADD_FAILURE() << "expected InvalidArgument";
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::InvalidArgument);
    EXPECT_NE(std::string(e.what()).find("unknown backend 'metal'"), std::string::npos) << e.what();
  }
  // "auto": a GPU through Vulkan, else the CPU (lavapipe is no GPU).
  const std::string chosen = hs::create_backend("auto")->name();
  EXPECT_TRUE(chosen == "cpu" || chosen == "vulkan") << chosen;
  // "vulkan": Vulkan where a device exists, else Unsupported naming Vulkan.
  try {
    const std::unique_ptr<hs::Backend> forced = hs::create_backend("vulkan");
    EXPECT_STREQ(forced->name(), "vulkan");
    hs::BuildRequest req;
    const hs::Strands cloud = hs_test::make_cloud(40, 8, 3, 0.004f, 0.6f);
    req.hair = {&cloud};
    req.light = hs_test::sun(glm::vec3(0, 0, -1));
    req.settings = hs_test::settings(32);
    req.method = hs::Method::Dc;
    EXPECT_EQ(forced->build_visibility(req).stats.backend, "vulkan");
#if HS_HAVE_VULKAN
    // A lost device: the build is redone on the CPU, and the backend stays there.
    setenv("HS_VULKAN_FAULT", "device-lost", 1);
    const hs::VisibilityMap map = forced->build_visibility(req);
    unsetenv("HS_VULKAN_FAULT");
    EXPECT_EQ(map.stats.backend, "cpu");
    EXPECT_EQ(map.stats.geometry_passes, 4);
    EXPECT_STREQ(forced->name(), "cpu");
#endif
  } catch (const hs::Error& e) {
    EXPECT_EQ(e.status(), hs::Status::Unsupported);
    EXPECT_NE(std::string(e.what()).find("Vulkan"), std::string::npos) << e.what();
  }
}
