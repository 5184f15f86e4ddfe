// Micro-benchmarks (Google Benchmark) of the pieces every pass is made of: fragment generation,
// each method's per-texel update, the lookup, and the optical weight. `hairshadow bench` times
// whole builds on real hair; these isolate the costs behind those numbers.
//
//   build/hs_microbench --benchmark_filter=Raster
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "cpu/cpu_backend.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_fragments.h"
#include "cpu/tile_raster_simd.h"
#include "io/hair_files.h"
#include "shadow/texel_math.h"

namespace {

// A reproducible cloud of curly strands in the unit ball (a linear congruential walk).
hs::Strands cloud(int strands, int points) {
  hs::Strands s;
  uint32_t state = 12345;
  const auto next = [&] {
    state = state * 1664525u + 1013904223u;
    return float(state >> 8) / float(1u << 24) * 2.0f - 1.0f;
  };
  for (int i = 0; i < strands; ++i) {
    glm::vec3 p(next(), next(), next());
    p *= 0.7f;
    glm::vec3 dir(next(), next(), next());
    for (int k = 0; k < points; ++k) {
      s.points.push_back(p);
      s.radius.push_back(0.002f);
      s.opacity.push_back(0.6f);
      dir = glm::normalize(dir + 0.6f * glm::vec3(next(), next(), next()) + glm::vec3(1e-3f));
      p += 0.05f * dir;
    }
    s.offsets.push_back(uint32_t(s.points.size()));
  }
  return s;
}

const hs::Strands& bench_cloud() {
  static const hs::Strands c = cloud(4000, 16);  // 60,000 segments
  return c;
}

void RasterFragments(benchmark::State& state) {
  hs::Settings st;
  st.shadow_resolution = int(state.range(0));
  hs::Light sun;
  sun.direction = {0.3f, 0.2f, -1.0f};
  const std::vector<const hs::Strands*> hair = {&bench_cloud()};
  const hs::LightView view = hs::LightView::fit(sun, bench_cloud().points, st.shadow_resolution);
  const hs::cpu::SegmentRaster raster(hair, view, st, uint64_t(1) << 32);
  uint64_t fragments = 0;
  for (auto _ : state) {
    float sink = 0.0f;
    for (uint32_t t = 0; t < raster.tile_count(); ++t)
      raster.rasterize_tile(t, [&](const hs::cpu::Fragment& f) { sink += f.b, ++fragments; });
    benchmark::DoNotOptimize(sink);
  }
  state.counters["fragments/s"] = benchmark::Counter(double(fragments), benchmark::Counter::kIsRate);
}
BENCHMARK(RasterFragments)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond);

void Build(benchmark::State& state) {
  hs::BuildRequest req;
  req.hair = {&bench_cloud()};
  req.light.direction = {0.3f, 0.2f, -1.0f};
  req.method = hs::all_methods()[size_t(state.range(0))];
  req.settings.shadow_resolution = 512;
  for (auto _ : state) benchmark::DoNotOptimize(hs::cpu::build_visibility(req).stats.fragments);
  state.SetLabel(hs::method_name(req.method));
}
BENCHMARK(Build)->DenseRange(0, int(hs::all_methods().size()) - 1)->Unit(benchmark::kMillisecond);

void Lookup(benchmark::State& state) {
  hs::BuildRequest req;
  req.hair = {&bench_cloud()};
  req.light.direction = {0.3f, 0.2f, -1.0f};
  req.method = state.range(0) ? hs::Method::Exact : hs::Method::Dc;
  req.settings.shadow_resolution = 512;
  const hs::VisibilityMap map = hs::cpu::build_visibility(req);
  const std::vector<glm::vec3>& points = bench_cloud().points;
  for (auto _ : state) {
    float sum = 0.0f;
    for (const glm::vec3& p : points) sum += map.transmittance(p);
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(points.size()));
  state.SetLabel(hs::method_name(req.method));
}
BENCHMARK(Lookup)->Arg(0)->Arg(1);

void OpticalWeight(benchmark::State& state) {
  std::vector<float> a(4096);
  for (size_t i = 0; i < a.size(); ++i) a[i] = float(i) / float(a.size());
  for (auto _ : state) {
    float sum = 0.0f;
    for (float x : a) sum += state.range(0) ? hs::texel::optical_weight(x) : -std::log1p(-std::min(x, 0.9999f));
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(a.size()));
  state.SetLabel(state.range(0) ? "texel::optical_weight" : "std::log1p");
}
BENCHMARK(OpticalWeight)->Arg(0)->Arg(1);

// Rasterizing every tile of Sintel at 1024^2 once into a tile buffer (issue 12's form): the scalar
// reference against the SIMD rasterizer on each Highway target this CPU runs. One thread, so
// "s/fragment" is core time per fragment. Compare in one run, interleaved:
//   build/hs_microbench --benchmark_filter=SintelTileRaster --benchmark_repetitions=5
//     --benchmark_enable_random_interleaving=true
const hs::cpu::SegmentRaster* sintel_raster() {
  static const std::unique_ptr<hs::cpu::SegmentRaster> raster = []() -> std::unique_ptr<hs::cpu::SegmentRaster> {
    const char* dir = std::getenv("HS_SHARED_DATA");
    const std::filesystem::path path =
        std::filesystem::path(dir && *dir ? dir : HS_SHARED_DATA_DIR) / "sintel" / "sintel_hair.tfx";
    if (!std::filesystem::exists(path)) return nullptr;
    hs::io::HairLoadOptions options;
    options.up = hs::io::UpAxis::Y;
    options.default_radius = 1e-4f;  // as `hairshadow bench` loads it (its --radius, --opacity)
    options.default_opacity = 0.5f;
    static const hs::Strands hair = hs::io::load_tfx(path.string(), options);
    hs::Settings st;
    st.shadow_resolution = 1024;
    hs::Light sun;
    sun.direction = glm::normalize(glm::vec3(0.4f, 0.3f, -1.0f));
    const hs::LightView view = hs::LightView::fit(sun, hair.points, st.shadow_resolution);
    return std::make_unique<hs::cpu::SegmentRaster>(std::vector<const hs::Strands*>{&hair}, view, st,
                                                    uint64_t(1) << 32);
  }();
  return raster.get();
}

// target: 0 for the scalar reference, else the Highway target to force.
void SintelTileRaster(benchmark::State& state, int64_t target) {
  const hs::cpu::SegmentRaster* raster = sintel_raster();
  if (!raster) {
    state.SkipWithError("Sintel data not found (set HS_SHARED_DATA)");
    return;
  }
  if (target) hs::cpu::force_simd_raster_target(target);
  hs::cpu::TileFragments buffer;
  buffer.reserve(1 << 20, false);
  uint64_t fragments = 0;
  for (auto _ : state) {
    fragments = 0;
    for (uint32_t t = 0; t < raster->tile_count(); ++t) {
      const bool fits = target ? hs::cpu::rasterize_tile_into_simd(*raster, t, buffer)
                               : hs::cpu::rasterize_tile_into_scalar(*raster, t, buffer);
      if (!fits) state.SkipWithError("a tile overflowed the buffer");
      fragments += buffer.count;
    }
    benchmark::DoNotOptimize(buffer.depth[0]);
  }
  if (target) hs::cpu::force_simd_raster_target(0);
  state.counters["fragments"] = double(fragments);
  state.counters["s/fragment"] =
      benchmark::Counter(double(fragments), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

const bool sintel_tile_raster_registered = [] {
  benchmark::RegisterBenchmark("SintelTileRaster/scalar", SintelTileRaster, int64_t(0))->Unit(benchmark::kMillisecond);
  for (int64_t target : hs::cpu::simd_raster_targets())
    benchmark::RegisterBenchmark((std::string("SintelTileRaster/") + hs::cpu::simd_target_name(target)).c_str(),
                                 SintelTileRaster, target)
        ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
