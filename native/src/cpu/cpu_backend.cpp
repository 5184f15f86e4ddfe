#include "cpu/cpu_backend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <string>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/error.h"
#include "cpu/pass_runner.h"
#include "cpu/segment_raster.h"
#include "cpu/triangle_raster.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

namespace hs::cpu {
namespace {

using texel::nearest_centre;  // named by the shared cluster-sum macros

// The plan's pass at a lambda of the kind it says it is.
template <class Visit>
void geometry(PassRunner& run, const PassPlan& p, Visit visit) {
  if (p.kind != PassKind::Geometry) fail(Status::Internal, std::string("'") + p.name + "' is not a geometry pass");
  run.geometry(p.name, visit);
}
template <class F>
void per_texel(PassRunner& run, const PassPlan& p, F f) {
  if (p.kind != PassKind::PerTexel) fail(Status::Internal, std::string("'") + p.name + "' is not a per-texel pass");
  run.per_texel(p.name, f);
}
[[noreturn]] void unplanned(const MethodPlan& plan, const PassPlan& p) {
  fail(Status::Internal, std::string("the CPU has no '") + p.name + "' pass for " + method_name(plan.method));
}

// Starts a map in the plan's layout, after its budget check.
void begin_map(const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  map.layers = plan.layout.layers;
  map.stride = plan.layout.stride;
  check_memory(plan.working_bytes(n_texels), budget, plan.budget_name);
  map.stats.bytes_per_texel = plan.bytes_per_texel;
}

// Pass 1 of dc, dc-fused and uniform: nearest and farthest fragment per texel.
void depth_range_pass(PassRunner& run, const PassPlan& p, std::vector<float>& z_min, std::vector<float>& z_max) {
  std::fill(z_min.begin(), z_min.end(), kNoFragmentDepth);
  std::fill(z_max.begin(), z_max.end(), -1.0f);
  geometry(run, p, [&](const Fragment& f) {
    z_min[f.texel] = std::min(z_min[f.texel], f.depth);
    z_max[f.texel] = std::max(z_max[f.texel], f.depth);
  });
}

// ---------------------------------------------------------------------------------------------
// dc and dc-fused: density clustering (ALGORITHM.md passes 1-6)
void build_dc(PassRunner& run, const MethodPlan& plan, const Settings& st, size_t n_texels, uint64_t budget,
              VisibilityMap& map) {
  const int K = st.clusters;
  const bool fused = plan.method == Method::DcFused;
  const TexelLayout& lay = plan.layout;
  begin_map(plan, n_texels, budget, map);
  std::vector<float> z_min(n_texels), z_max(n_texels);
  // Pass 2's sums per texel: W[K], M[K] (and, fused, Q[K]); see HS_ADD_TO_CLUSTER_MEANS and
  // HS_ADD_TO_CLUSTER_MOMENTS (texel_math_shared.h).
  // Each array allocated where the pass that first writes it runs, so that a cancelled or
  // refused build stops before the rest is allocated.
  const int acc = fused ? 3 : 2;
  std::vector<float> sums, mu;
  std::vector<uint8_t> n_clusters;
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::DepthRange: depth_range_pass(run, p, z_min, z_max); break;
      case PassId::ClusterMeans:
      case PassId::ClusterMeansSpread:
        // One k-means step from uniform centres.
        sums.assign(n_texels * size_t(acc * K), 0.0f);
        geometry(run, p, [&](const Fragment& f) {
          float c[texel::kMaxK];
          for (int k = 0; k < K; ++k) c[k] = texel::initial_centre(k, K, z_min[f.texel], z_max[f.texel], st.init_scale);
          float* s = sums.data() + size_t(f.texel) * size_t(acc * K);
          float* const M = s + K;
          if (fused) {
            float* const Q = s + 2 * K;
            HS_ADD_TO_CLUSTER_MOMENTS(c, K, f.depth, f.b, s, M, Q);
          } else {
            HS_ADD_TO_CLUSTER_MEANS(c, K, f.depth, f.b, s, M);
          }
        });
        mu.assign(n_texels * size_t(K), 0.0f);
        n_clusters.assign(n_texels, 0);
        map.texels.assign(n_texels * size_t(map.stride), 0.0f);
        break;
      case PassId::BinsFused:
        per_texel(run, p, [&](size_t i) {
          const float* s = sums.data() + i * size_t(3 * K);
          float m[texel::kMaxK], sigma[texel::kMaxK];
          const int n = texel::clusters_from_moments(s, s + K, s + 2 * K, K, z_min[i], z_max[i], st.init_scale, m, sigma);
          float* t = map.texels.data() + i * size_t(lay.stride);
          if (n) texel::cluster_bins(m, sigma, n, z_min[i], z_max[i], t + lay.left, t + lay.right);
          std::copy(m, m + n, mu.data() + i * size_t(K));
          n_clusters[i] = uint8_t(n);
        });
        break;
      case PassId::Means:
        per_texel(run, p, [&](size_t i) {
          const float* s = sums.data() + i * size_t(2 * K);
          n_clusters[i] = uint8_t(texel::cluster_means(s, s + K, K, mu.data() + i * size_t(K)));
        });
        break;
      case PassId::ClusterSpread:
        // Pass 3: spread about the nearest mean (HS_ADD_TO_CLUSTER_SPREAD): W'[K], S[K].
        std::fill(sums.begin(), sums.end(), 0.0f);
        geometry(run, p, [&](const Fragment& f) {
          float* s = sums.data() + size_t(f.texel) * size_t(2 * K);
          const float* const m = mu.data() + size_t(f.texel) * size_t(K);
          const int n = n_clusters[f.texel];
          float* const S = s + K;
          HS_ADD_TO_CLUSTER_SPREAD(m, n, f.depth, f.b, s, S);
        });
        break;
      case PassId::Bins:
        per_texel(run, p, [&](size_t i) {
          const int n = n_clusters[i];
          if (!n) return;
          const float* s = sums.data() + i * size_t(2 * K);
          float sigma[texel::kMaxK];
          texel::cluster_spreads(s, s + K, n, sigma);
          float* t = map.texels.data() + i * size_t(lay.stride);
          texel::cluster_bins(mu.data() + i * size_t(K), sigma, n, z_min[i], z_max[i], t + lay.left, t + lay.right);
        });
        break;
      case PassId::Histogram:
        // Pass 5: histogram into the bins.
        geometry(run, p, [&](const Fragment& f) {
          float* t = map.texels.data() + size_t(f.texel) * size_t(lay.stride);
          const int k = texel::histogram_bin(t + lay.left, t + lay.right, mu.data() + size_t(f.texel) * size_t(K),
                                             n_clusters[f.texel], f.depth);
          t[lay.weights + k] += f.b;
        });
        break;
      default: unplanned(plan, p);
    }
}

// ---------------------------------------------------------------------------------------------
void build_uniform(PassRunner& run, const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  const TexelLayout& lay = plan.layout;
  const int N = lay.layers;
  begin_map(plan, n_texels, budget, map);
  map.texels.assign(n_texels * size_t(lay.stride), 0.0f);
  std::vector<float> z_min(n_texels), z_max(n_texels);
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::DepthRange: depth_range_pass(run, p, z_min, z_max); break;
      case PassId::UniformHistogram:
        geometry(run, p, [&](const Fragment& f) {
          float* t = map.texels.data() + size_t(f.texel) * size_t(lay.stride);
          t[lay.weights + texel::uniform_bin(z_min[f.texel], z_max[f.texel], N, f.depth)] += f.b;
        });
        break;
      default: unplanned(plan, p);
    }
  for (size_t i = 0; i < n_texels; ++i) {
    float* t = map.texels.data() + i * size_t(lay.stride);
    t[lay.z_min] = z_min[i], t[lay.z_max] = z_max[i];
  }
}

void build_osm(PassRunner& run, const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  const TexelLayout& lay = plan.layout;
  const int N = lay.layers;
  begin_map(plan, n_texels, budget, map);
  map.texels.assign(n_texels * size_t(lay.stride), 0.0f);
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::Slices:
        // One pass that bins each fragment into its slice (Sintorn & Assarsson's single-pass
        // form); the original renders the hair once per slice.
        geometry(run, p, [&](const Fragment& f) {
          float* t = map.texels.data() + size_t(f.texel) * size_t(lay.stride);
          t[lay.weights + texel::uniform_bin(0.0f, 1.0f, N, f.depth)] += f.b;
        });
        break;
      default: unplanned(plan, p);
    }
}

void build_dom(PassRunner& run, const MethodPlan& plan, const Settings& st, size_t n_texels, uint64_t budget,
               VisibilityMap& map) {
  const TexelLayout& lay = plan.layout;
  const int K = lay.layers;
  begin_map(plan, n_texels, budget, map);
  map.set_dom_exponent(st.dom_exponent);
  map.texels.assign(n_texels * size_t(lay.stride), 0.0f);
  for (size_t i = 0; i < n_texels; ++i) map.texels[i * size_t(lay.stride) + size_t(lay.z_front)] = kNoFragmentDepth;
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::FrontDepth:
        geometry(run, p, [&](const Fragment& f) {
          float& z0 = map.texels[size_t(f.texel) * size_t(lay.stride) + size_t(lay.z_front)];
          z0 = std::min(z0, f.depth);
        });
        break;
      case PassId::Layers: {
        // The map's layer ends, computed once (the device gets the same: PassParams::dom_layer_end).
        geometry(run, p, [&](const Fragment& f) {
          float* t = map.texels.data() + size_t(f.texel) * size_t(lay.stride);
          t[lay.weights + texel::dom_layer(t[lay.z_front], f.depth, K, map.dom_layer_end)] += f.b;
        });
        break;
      }
      default: unplanned(plan, p);
    }
}

void build_depth(PassRunner& run, const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  const TexelLayout& lay = plan.layout;
  begin_map(plan, n_texels, budget, map);
  map.texels.assign(n_texels * size_t(lay.stride), kNoFragmentDepth);
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::Depth:
        geometry(run, p, [&](const Fragment& f) {
          float& z = map.texels[size_t(f.texel) * size_t(lay.stride) + size_t(lay.z_min)];
          if (f.core) z = std::min(z, f.depth);
        });
        break;
      default: unplanned(plan, p);
    }
}

void build_exact(PassRunner& run, const MethodPlan& plan, size_t n_texels, uint64_t budget, VisibilityMap& map) {
  begin_map(plan, n_texels, budget, map);
  std::vector<uint32_t> count(n_texels, 0);
  for (const PassPlan& p : plan.passes) switch (p.id) {
      case PassId::ExactCount: {
        geometry(run, p, [&](const Fragment& f) { ++count[f.texel]; });
        const uint64_t total = std::accumulate(count.begin(), count.end(), uint64_t(0));
        check_memory(exact_fragment_bytes(n_texels, total), budget, kExactFragmentsBudgetName);
        if (total >= (uint64_t(1) << 32)) fail(Status::OutOfMemory, "exact reference: more than 2^32 fragments");
        map.exact_offsets.assign(n_texels + 1, 0);
        for (size_t i = 0; i < n_texels; ++i) map.exact_offsets[i + 1] = map.exact_offsets[i] + count[i];
        map.exact_depth.resize(total);
        map.exact_optical_depth.resize(total);
        std::fill(count.begin(), count.end(), 0);  // reused as the per-texel cursor
        map.stats.bytes_per_texel = exact_bytes_per_texel(n_texels, total);
        break;
      }
      case PassId::ExactFill:
        geometry(run, p, [&](const Fragment& f) {
          const uint32_t at = map.exact_offsets[f.texel] + count[f.texel]++;
          map.exact_depth[at] = f.depth;
          map.exact_optical_depth[at] = f.b;
        });
        break;
      case PassId::ExactSort:
        per_texel(run, p, [&](size_t i) {
          const uint32_t begin = map.exact_offsets[i], end = map.exact_offsets[i + 1];
          if (end - begin < 1) return;
          std::vector<std::pair<float, float>> frags(end - begin);
          for (uint32_t j = begin; j < end; ++j) frags[j - begin] = {map.exact_depth[j], map.exact_optical_depth[j]};
          std::sort(frags.begin(), frags.end());
          double T = 0.0;  // prefix sum in double: this is the reference
          for (uint32_t j = begin; j < end; ++j) {
            T += frags[j - begin].second;
            map.exact_depth[j] = frags[j - begin].first;
            map.exact_optical_depth[j] = float(T);
          }
        });
        break;
      default: unplanned(plan, p);
    }
}

}  // namespace

std::vector<float> mesh_depth(const std::vector<const Mesh*>& meshes, const LightView& view, float bias) {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;
  for (const Mesh* m : meshes) {
    const uint32_t base = uint32_t(positions.size());
    positions.insert(positions.end(), m->positions.begin(), m->positions.end());
    for (uint32_t i : m->indices) indices.push_back(base + i);
  }
  const RasterProjection proj = view.raster_projection();
  const float clip_z = light_mesh_clip_z(proj.far_z);
  const std::vector<SurfaceSample> s = rasterize_triangles(positions, indices, proj, clip_z, false);
  std::vector<float> depth(s.size());
  for (size_t i = 0; i < s.size(); ++i) depth[i] = s[i].triangle == ~0u ? kNoOccluderDepth : s[i].depth + bias;
  return depth;
}

void run_method_passes(PassRunner& run, Method method, const Settings& st, uint64_t budget, VisibilityMap& map) {
  const size_t n_texels = size_t(run.raster().width()) * size_t(run.raster().height());
  const MethodPlan plan = method_plan(method, st);
  switch (method) {
    case Method::Dc:
    case Method::DcFused: build_dc(run, plan, st, n_texels, budget, map); break;
    case Method::Uniform: build_uniform(run, plan, n_texels, budget, map); break;
    case Method::Osm: build_osm(run, plan, n_texels, budget, map); break;
    case Method::Dom: build_dom(run, plan, st, n_texels, budget, map); break;
    case Method::Depth: build_depth(run, plan, n_texels, budget, map); break;
    case Method::Exact: build_exact(run, plan, n_texels, budget, map); break;
  }
}

VisibilityMap build_visibility(const BuildRequest& req) {
  const PreparedRequest prepared = prepare_request(req);
  const Settings& st = prepared.settings;
  const int res = prepared.resolution;
  const uint64_t limit = prepared.memory_limit;

  VisibilityMap map = start_map(req, prepared, "cpu");

  tbb::task_arena arena(st.threads > 0 ? st.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    const auto t0 = Clock::now();
    map.view = fit_light_view(req, res);
    SegmentRaster raster(req.hair, map.view, st, limit);
    map.stats.passes.push_back({"setup", ms_since(t0), false});
    if (!req.meshes.empty()) {
      // Opaque casters first: their depth (plus mesh_bias, against self-shadowing) ends every
      // texel's visibility function, and hair behind it is dropped before any method sees it.
      const auto t1 = Clock::now();
      check_memory(uint64_t(res) * uint64_t(res) * 24, limit, "mesh depth");
      map.opaque_depth = mesh_depth(req.meshes, map.view, st.mesh_bias);
      raster.set_opaque_depth(&map.opaque_depth);
      map.stats.passes.push_back({"mesh depth", ms_since(t1), false});
    }
    const uint64_t budget = limit > raster.memory_bytes() ? limit - raster.memory_bytes() : 0;

    PassRunner run(raster, req.cancel, map.stats);
    run_method_passes(run, req.method, st, budget, map);
    map.stats.peak_bytes = raster.memory_bytes() + map.texels.size() * 4 + map.exact_depth.size() * 8 +
                           map.exact_offsets.size() * 4 + map.opaque_depth.size() * 4;
  });
  for (const PassTiming& p : map.stats.passes) map.stats.build_ms += p.ms;
  return map;
}

}  // namespace hs::cpu
