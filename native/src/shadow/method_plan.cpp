#include "shadow/method_plan.h"

#include <algorithm>
#include <string>

#include "core/error.h"

namespace hs {

static_assert(kNoFragmentDepth == 2.0f && kNoOccluderDepth == 3.0e38f, "the sentinels the maps were built with");

int method_layers(Method method, const Settings& st) {
  switch (method) {
    case Method::Dc:
    case Method::DcFused: return st.clusters;
    case Method::Uniform: return st.uniform_bins;
    case Method::Osm: return st.osm_slices;
    case Method::Dom: return st.dom_layers;
    case Method::Depth: return 1;
    case Method::Exact: return 0;
    case Method::Occ: return st.occ_slabs;
    case Method::Avsm: return st.avsm_nodes;
    case Method::Moments: return 2 * st.moment_pairs;
    case Method::Fom: return st.fom_coefficients;
    case Method::DcPlus: return st.dcplus_clusters;
  }
  return 0;
}

uint32_t method_format(Method method, const Settings& st) {
  if (method != Method::DcPlus) return 0;
  return (st.dcplus_storage == 1 ? HS_DCPLUS_Q16 : 0u) | (st.dcplus_occupancy >= 1 ? HS_DCPLUS_OCCUPANCY : 0u) |
         (st.dcplus_occupancy == 2 ? HS_DCPLUS_FRONT_CELLS : 0u) |
         (st.dcplus_reconstruction == 0 ? HS_DCPLUS_RAMP : 0u);
}

namespace {

constexpr PassKind G = PassKind::Geometry, T = PassKind::PerTexel;

std::vector<PassPlan> passes(Method method, const Settings& st) {
  switch (method) {
    case Method::DcPlus: {
      static const char* const lloyd_names[] = {"lloyd step 1", "lloyd step 2", "lloyd step 3"};
      std::vector<PassPlan> p = {{PassId::DcPlusRange, G, "depth range", "dcplus_range", nullptr},
                                 {PassId::DcPlusCentres, T, "centres", "dcplus_centres", nullptr}};
      for (int i = 0; i < st.dcplus_lloyd_steps && i < 3; ++i)
        p.push_back({PassId::DcPlusLloyd, G, lloyd_names[i], "dcplus_lloyd", nullptr});
      if (st.dcplus_reconstruction == 0) p.push_back({PassId::DcPlusHistogram, G, "histogram", "dcplus_histogram", nullptr});
      p.push_back({PassId::DcPlusPack, T, "pack", "dcplus_pack", nullptr});
      return p;
    }
    case Method::Dc:
      return {{PassId::DepthRange, G, "depth range", "depth_range", nullptr},
              {PassId::ClusterMeans, G, "cluster means", "cluster_means", nullptr},
              {PassId::Means, T, "means", "means", nullptr},
              {PassId::ClusterSpread, G, "cluster spread", "cluster_spread", nullptr},
              {PassId::Bins, T, "bins", "bins", nullptr},
              {PassId::Histogram, G, "histogram", "histogram", nullptr}};
    case Method::DcFused:
      return {{PassId::DepthRange, G, "depth range", "depth_range", nullptr},
              {PassId::ClusterMeansSpread, G, "cluster means+spread", "cluster_means_fused", nullptr},
              {PassId::BinsFused, T, "bins", "bins_fused", nullptr},
              {PassId::Histogram, G, "histogram", "histogram", nullptr}};
    case Method::Uniform:
      return {{PassId::DepthRange, G, "depth range", "depth_range", nullptr},
              {PassId::UniformHistogram, G, "histogram", "uniform_histogram", nullptr}};
    case Method::Osm: return {{PassId::Slices, G, "slices", "osm_slices", nullptr}};
    case Method::Dom:
      return {{PassId::FrontDepth, G, "front depth", "dom_front", nullptr},
              {PassId::Layers, G, "layers", "dom_layers", nullptr}};
    case Method::Depth: return {{PassId::Depth, G, "depth", "depth_map", nullptr}};
    case Method::Exact:
      return {{PassId::ExactCount, G, "count", "exact_count", nullptr},
              {PassId::ExactFill, G, "fill", "exact_fill", nullptr},
              {PassId::ExactSort, T, "sort", "exact_sort", "exact_sort_f64"}};
    case Method::Occ:
      return {{PassId::OccRange, G, "depth range", "occ_range", nullptr},
              {PassId::OccBits, G, "occupancy", "occ_bits", nullptr}};
    case Method::Avsm: return {{PassId::AvsmNodes, G, "nodes", nullptr, nullptr}};
    case Method::Moments:
      return {{PassId::DepthRange, G, "depth range", nullptr, nullptr},
              {PassId::MomentsSums, G, "moments", nullptr, nullptr}};
    case Method::Fom:
      return {{PassId::DepthRange, G, "depth range", nullptr, nullptr},
              {PassId::FomSums, G, "fourier", nullptr, nullptr}};
  }
  return {};
}

}  // namespace

MethodPlan method_plan(Method method, const Settings& st) {
  MethodPlan p;
  p.method = method;
  p.layout = texel_layout(method, method_layers(method, st), method_format(method, st),
                          method == Method::Occ ? 32 * st.occ_words : 0);
  p.passes = passes(method, st);
  const uint64_t f = sizeof(float), stride = uint64_t(p.layout.stride);
  const uint64_t texels = f * stride;
  switch (method) {
    case Method::Dc:
    case Method::DcFused: {
      const uint64_t K = uint64_t(st.clusters), acc = method == Method::DcFused ? 3 : 2;
      p.bytes_per_texel = 12.0 * double(K);  // K x (L, R, B) in fp32
      // The CPU's z_min, z_max, sums (acc K), means (K), the map (3K) in floats, cluster counts in bytes.
      p.working_bytes_per_texel = f * (2 + acc * K + K + 3 * K) + 1;
      p.budget_name = "density clustering";
      p.buffers = {{WorkBuffer::DepthRange, "depth range per texel", 2 * f},
                   {WorkBuffer::ClusterSums, "cluster sums per texel", f * acc * K},
                   {WorkBuffer::ClusterMeans, "cluster means per texel", f * K},
                   {WorkBuffer::ClusterCounts, "cluster counts per texel", 4},
                   {WorkBuffer::Texels, "visibility map texels", texels}};
      break;
    }
    case Method::Uniform:
      p.bytes_per_texel = 4.0 * double(stride);
      p.working_bytes_per_texel = texels;
      p.budget_name = "uniform histogram";
      p.buffers = {{WorkBuffer::DepthRange, "depth range per texel", 2 * f},
                   {WorkBuffer::Texels, "visibility map texels", texels}};
      break;
    case Method::Osm:
    case Method::Dom:
    case Method::Depth:
      p.bytes_per_texel = 4.0 * double(stride);
      p.working_bytes_per_texel = texels;
      p.budget_name = method == Method::Osm   ? "opacity shadow map"
                      : method == Method::Dom ? "deep opacity map"
                                              : "depth map";
      p.buffers = {{WorkBuffer::Texels, "visibility map texels", texels}};
      break;
    case Method::DcPlus: {
      const uint64_t K = uint64_t(st.dcplus_clusters);
      const uint64_t slices = st.dcplus_init == 1 ? uint64_t(st.dcplus_init_slices) : 0;
      p.bytes_per_texel = double(texels);
      // The device's per-texel buffers (the CPU keeps them per tile): the range and max b, the
      // quantile histogram (256 B at 64 slices, during the first passes), the clusters, n and the
      // bits, and the map.
      p.working_bytes_per_texel = f * (3 + slices + 3 * K) + 12 + texels;
      p.budget_name = "density clustering (dc-plus)";
      p.buffers = {{WorkBuffer::DepthRange, "depth range per texel", 3 * f},
                   {WorkBuffer::ClusterSums, "quantile histogram per texel", std::max<uint64_t>(slices, 1) * f},
                   {WorkBuffer::ClusterMeans, "clusters per texel", 3 * K * f},
                   {WorkBuffer::ClusterCounts, "cluster counts and bits per texel", 12},
                   {WorkBuffer::Texels, "visibility map texels", texels}};
      break;
    }
    case Method::Exact:
      p.working_bytes_per_texel = 2 * sizeof(uint32_t);  // counts and offsets
      p.budget_name = "exact reference (offsets)";
      p.buffers = {{WorkBuffer::ExactOffsets, "exact fragment offsets", sizeof(uint32_t)}};
      break;
    case Method::Occ:
      p.bytes_per_texel = 4.0 * double(stride);
      // The CPU's per-texel state is tile-local; the device keeps z_min, z_max, the largest b.
      p.working_bytes_per_texel = texels + 3 * f;
      p.budget_name = "occupancy map";
      p.buffers = {{WorkBuffer::DepthRange, "depth range and largest b per texel", 3 * f},
                   {WorkBuffer::Texels, "visibility map texels", texels}};
      break;
    case Method::Avsm:
    case Method::Moments:
    case Method::Fom:
      // Their per-texel working state is tile-local (cpu/baseline_programs.cpp): only the map.
      p.bytes_per_texel = 4.0 * double(stride);
      p.working_bytes_per_texel = texels;
      p.budget_name = method == Method::Avsm      ? "adaptive volumetric shadow map"
                      : method == Method::Moments ? "moment shadow map"
                                                  : "Fourier opacity map";
      break;
  }
  return p;
}

bool has_device_passes(Method method) {
  for (const PassPlan& p : passes(method, Settings{}))
    if (!p.pipeline) return false;
  return true;
}

const PassPlan& MethodPlan::pass(PassId id) const {
  for (const PassPlan& p : passes)
    if (p.id == id) return p;
  fail(Status::Internal, std::string("the ") + method_name(method) + " plan has no such pass");
}

uint64_t exact_fragment_bytes(uint64_t n_texels, uint64_t fragments) { return fragments * 8 + n_texels * 8; }

double exact_bytes_per_texel(uint64_t n_texels, uint64_t fragments) {
  return (4.0 * double(n_texels + 1) + 8.0 * double(fragments)) / double(n_texels);
}

}  // namespace hs
