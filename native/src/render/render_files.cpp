#include "render/render_files.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "shadow/method_plan.h"
#include "shadow/texel_math.h"

namespace hs::render {

io::FlatImage render_image(const RenderOutput& out, std::vector<io::ExrAttribute> attributes) {
  io::FlatImage img;
  img.width = out.width;
  img.height = out.height;
  const size_t n = size_t(out.width) * size_t(out.height);
  const char* rgba[4] = {"R", "G", "B", "A"};
  for (int c = 0; c < 4; ++c) {
    io::ImageChannel ch{rgba[c], std::vector<float>(n)};
    for (size_t i = 0; i < n; ++i) ch.pixels[i] = out.rgba[4 * i + size_t(c)];
    img.channels.push_back(std::move(ch));
  }
  img.channels.push_back({"Z", {out.depth.begin(), out.depth.end()}});
  img.channels.push_back({"HairAlpha", {out.hair_alpha.begin(), out.hair_alpha.end()}});
  img.channels.push_back({"HairVisibility", {out.visibility.begin(), out.visibility.end()}});
  for (const RenderTiming& t : out.timings) attributes.push_back({"hairshadow/ms/" + t.name, t.ms});
  attributes.push_back({"hairshadow/shadow_ms", out.shadow_ms});
  attributes.push_back({"hairshadow/camera_ms", out.camera_ms});
  img.attributes = std::move(attributes);
  return img;
}

io::DeepImage deep_visibility_image(const VisibilityMap& map) {
  if (map.resolution <= 0) fail(Status::InvalidOperation, "deep export: the visibility map is empty");
  if (is_baseline(map.method))
    fail(Status::Unsupported, std::string("deep export: the baseline '") + method_name(map.method) +
                                  "' has no deep-sample form (export dc, dc-fused, exact, uniform, osm, dom or depth)");
  io::DeepImage img;
  const int res = map.resolution;
  img.width = img.height = res;
  const size_t n = size_t(res) * size_t(res);
  img.sample_offsets.assign(n + 1, 0);
  const float near = map.view.near_z(), span = map.view.far_z() - map.view.near_z();
  const auto world = [&](float d) { return near + d * span; };
  for (size_t i = 0; i < n; ++i) {
    const float* t = map.texels.empty() ? nullptr : map.texels.data() + i * size_t(map.stride);
    const auto add = [&](float z0, float z1, float optical_depth) {
      if (!(optical_depth > 0.0f)) return;
      // A float alpha cannot hold 1 - exp(-B) for large B (it rounds to 1, which would make a
      // volume sample opaque at its front), so dense volume bins split into equal parts of B <= 8;
      // uniform density makes the split exact.
      const int parts = (z1 > z0 && std::isfinite(optical_depth)) ? std::max(1, int(std::ceil(optical_depth / 8.0f))) : 1;
      for (int p = 0; p < parts; ++p) {
        img.z.push_back(world(z0 + (z1 - z0) * float(p) / float(parts)));
        img.z_back.push_back(world(z0 + (z1 - z0) * float(p + 1) / float(parts)));
        img.alpha.push_back(std::isinf(optical_depth) ? 1.0f : 1.0f - std::exp(-optical_depth / float(parts)));
      }
    };
    const TexelLayout lay = texel_layout(map.method, map.layers, map.format, map.occ_bits);
    const int K = lay.layers;
    switch (map.method) {
      case Method::Dc:
      case Method::DcFused:
        for (int k = 0; k < K; ++k) add(lay.L(t, k), lay.R(t, k), lay.B(t, k));
        break;
      case Method::Uniform: {
        const float z_min = t[lay.z_min], z_max = t[lay.z_max];
        if (z_max >= z_min)
          for (int j = 0; j < K; ++j)
            add(z_min + (z_max - z_min) * float(j) / float(K), z_min + (z_max - z_min) * float(j + 1) / float(K),
                lay.B(t, j));
        break;
      }
      case Method::Osm:
        for (int j = 0; j < K; ++j) add(float(j) / float(K), float(j + 1) / float(K), lay.B(t, j));
        break;
      case Method::Dom: {
        const float z0 = t[lay.z_front];
        float start = z0;
        for (int k = 0; k < K; ++k) {
          const float end = z0 + map.dom_layer_end[k];
          add(start, end, lay.B(t, k));
          start = end;
        }
        break;
      }
      case Method::Depth:
        if (t[lay.z_min] != kNoFragmentDepth) add(t[lay.z_min], t[lay.z_min], INFINITY);
        break;
      case Method::Occ:
      case Method::Avsm:
      case Method::Moments:
      case Method::Fom: break;  // refused above
      case Method::DcPlus: {
        // Gaussian clusters are not uniform volumes: T(s) sampled at 64 equal steps of
        // [z_min, z_max] (volume samples reproduce it linearly between them), the part in front of
        // z_min and the part behind z_max as point samples.
        const float z_min = t[lay.z_min], z_max = t[lay.z_max];
        if (!(z_max >= z_min)) break;
        const int x = int(i % size_t(res)), y = int(i / size_t(res));
        constexpr int kSteps = 64;
        float prev = map.texel_optical_depth(x, y, z_min);
        add(z_min, z_min, prev);
        for (int j = 1; j <= kSteps && z_max > z_min; ++j) {
          const float z0 = z_min + (z_max - z_min) * float(j - 1) / float(kSteps);
          const float z1 = j == kSteps ? z_max : z_min + (z_max - z_min) * float(j) / float(kSteps);
          const float T = map.texel_optical_depth(x, y, z1);
          add(z0, z1, T - prev);
          prev = T;
        }
        add(z_max, z_max, map.texel_optical_depth(x, y, 2.0f * kNoFragmentDepth) - prev);
        break;
      }
      case Method::Exact: {
        float prev = 0.0f;
        for (uint32_t j = map.exact_offsets[i]; j < map.exact_offsets[i + 1]; ++j) {
          add(map.exact_depth[j], map.exact_depth[j], map.exact_optical_depth[j] - prev);
          prev = map.exact_optical_depth[j];
        }
        break;
      }
    }
    if (!map.opaque_depth.empty() && map.opaque_depth[i] != kNoOccluderDepth) add(map.opaque_depth[i], map.opaque_depth[i], INFINITY);
    img.sample_offsets[i + 1] = uint32_t(img.z.size());
  }
  // Deep pixels are stored sorted by Z (the compositing tools' expectation).
  for (size_t i = 0; i < n; ++i) {
    const uint32_t b = img.sample_offsets[i], e = img.sample_offsets[i + 1];
    std::vector<uint32_t> order(e - b);
    for (uint32_t j = 0; j < e - b; ++j) order[j] = b + j;
    std::stable_sort(order.begin(), order.end(), [&](uint32_t p, uint32_t q) { return img.z[p] < img.z[q]; });
    std::vector<float> z(e - b), zb(e - b), a(e - b);
    for (uint32_t j = 0; j < e - b; ++j) z[j] = img.z[order[j]], zb[j] = img.z_back[order[j]], a[j] = img.alpha[order[j]];
    std::copy(z.begin(), z.end(), img.z.begin() + b);
    std::copy(zb.begin(), zb.end(), img.z_back.begin() + b);
    std::copy(a.begin(), a.end(), img.alpha.begin() + b);
  }
  img.attributes.push_back({"hairshadow/method", std::string(method_name(map.method))});
  img.attributes.push_back({"hairshadow/near", double(map.view.near_z())});
  img.attributes.push_back({"hairshadow/far", double(map.view.far_z())});
  img.attributes.push_back({"hairshadow/projection", std::string(map.view.perspective() ? "perspective" : "orthographic")});
  std::string m;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m += (m.empty() ? "" : " ") + std::to_string(map.view.view_matrix()[c][r]);
  img.attributes.push_back({"hairshadow/world_to_light", m});
  return img;
}

float deep_transmittance(const io::DeepImage& img, size_t pixel, float z) {
  float v = 1.0f;
  for (uint32_t j = img.sample_offsets[pixel]; j < img.sample_offsets[pixel + 1]; ++j) {
    const float z0 = img.z[j], z1 = img.z_back[j], a = img.alpha[j];
    if (z <= z0) continue;
    if (a >= 1.0f) {
      // An opaque sample blocks everything strictly behind its front.
      v = 0.0f;
      continue;
    }
    const float fraction = z1 > z0 ? std::min(1.0f, (z - z0) / (z1 - z0)) : 1.0f;
    v *= std::pow(1.0f - a, fraction);
  }
  return v;
}

}  // namespace hs::render
