// The `hairshadow` command line: `eval` measures every shadow method's transmittance error against
// the exact reference on real hair, `bench` measures their build cost against a plain depth map.
#include <csignal>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/params.h"
#include "core/timing.h"
#include "io/exr_io.h"
#include "io/atomic_file.h"
#include "io/hair_files.h"
#include "io/png_io.h"
#include "io/scene_file.h"
#include "render/render_files.h"
#include "render/renderer.h"
#include "select/backend_select.h"

namespace {

struct Inputs {
  std::vector<std::string> hair_files;
  std::string up = "y";
  std::string light_dir, light_pos;
  int shadow_res = 1024;
  std::string methods = "all";
  std::vector<std::string> sets;  // NAME=VALUE
  float radius = 1e-4f;
  float opacity = 0.5f;
  bool json = false;
  std::string backend = "cpu";
  // eval only (the quality study, scripts/quality_study.py):
  std::string hair_offset;     // X,Y,Z: every strand translated rigidly
  std::string view_fit_span;   // X,Y,Z: the view fitted to the hair swept from its place by this
  bool split_receivers = false;
  std::string receivers_file;  // receivers at these points instead of the segment midpoints
  std::string dump_v;          // .npy of V per receiver: exact first, then each method
  std::string dump_texel;      // JSON of one texel's fragments and every method's T(s)
  std::string texel;           // X,Y of that texel; empty = the texel with the most fragments
  std::vector<std::string> variants;  // LABEL=METHOD[:NAME=VALUE,...]
  bool methods_given = false;         // --methods on the command line (else only the variants run)
};

// --set's help: every parameter of the table with its type, range and default.
std::string set_help() {
  std::string help = "Any parameter as NAME=VALUE:";
  for (const hs::ParamInfo& p : hs::settings_params())
    help += std::string("\n  ") + p.name + " (" + (p.type == hs::ParamType::Int ? "int" : "float") + " in " +
            p.range_text() + (*p.units ? std::string(" ") + p.units : "") + ", default " +
            hs::number_text(p.default_value) + (p.choices ? std::string(", or by name: ") + p.choices : "") +
            "): " + p.description;
  return help;
}

// A CLI11 check of a render parameter's (closed, integer) range from the table.
CLI::Range render_range(const char* name) {
  const hs::ParamInfo& p = hs::render_param(name);
  return CLI::Range(int(p.min), int(p.max));
}

void add_inputs(CLI::App& cmd, Inputs& in) {
  cmd.add_option("--hair", in.hair_files, "Hair file (.tfx or .hair); repeat for several")->required();
  cmd.add_option("--up", in.up, "Up axis of the hair files")->check(CLI::IsMember({"y", "z"}));
  auto* dir = cmd.add_option("--light-dir", in.light_dir, "Sun light: direction light travels, X,Y,Z (Z-up world)");
  auto* pos = cmd.add_option("--light-pos", in.light_pos, "Point light (perspective view) at X,Y,Z");
  dir->excludes(pos);
  cmd.add_option("--shadow-res", in.shadow_res, "Light-view resolution in texels per side");
  cmd.add_option("--methods", in.methods, "Comma-separated methods, or all: dc,dc-fused,exact,uniform,osm,dom,depth,dc-plus; baselines: occ,avsm,moments,fom (CPU; Vulkan builds occ)");
  cmd.add_option("--set", in.sets, set_help());
  cmd.add_option("--radius", in.radius, "Strand radius (world units) where the file has none");
  cmd.add_option("--opacity", in.opacity, "Strand opacity where the file has none");
  cmd.add_flag("--json", in.json, "Print one JSON object instead of a table");
  cmd.add_option("--backend", in.backend, "Build on: cpu, vulkan or auto")->check(CLI::IsMember({"cpu", "vulkan", "auto"}));
}

void add_eval_options(CLI::App& cmd, Inputs& in) {
  cmd.add_option("--hair-offset", in.hair_offset, "Translate every strand by X,Y,Z (world units) before building");
  cmd.add_option("--view-fit-span", in.view_fit_span,
                 "Fit the light view to the hair swept from its place to place + X,Y,Z, so runs with --hair-offset "
                 "on that path share one view (otherwise the view follows the hair)");
  cmd.add_flag("--split-receivers", in.split_receivers,
               "Build the maps from even strands only; report the error on receivers of kept strands and of "
               "left-out strands (shadow from other strands only) separately");
  cmd.add_option("--receivers", in.receivers_file,
                 "Receivers from a text file of X Y Z triples (world units) instead of the segment midpoints");
  cmd.add_option("--dump-v", in.dump_v,
                 "Write V per receiver as a float32 .npy, shape (1 + methods, receivers): exact, then each method");
  cmd.add_option("--dump-texel", in.dump_texel,
                 "Write one texel's fragments (depth, optical depth) and every method's T(s) as JSON");
  cmd.add_option("--texel", in.texel, "X,Y of the texel --dump-texel writes (default: the one with most fragments)");
  cmd.add_option("--variant", in.variants,
                 "LABEL=METHOD[:NAME=VALUE,...]: a method with its own parameters, reported as LABEL (repeatable; "
                 "with --variant and no --methods only the variants run; all share one exact reference)");
}

glm::vec3 parse_vec3(const std::string& s, const char* what) {
  std::stringstream ss(s);
  float v[3];
  char comma;
  if (!(ss >> v[0] >> comma >> v[1] >> comma >> v[2]) || !std::isfinite(v[0] + v[1] + v[2]))
    hs::fail(hs::Status::InvalidArgument, std::string(what) + " must be X,Y,Z with finite numbers, got '" + s + "'");
  return {v[0], v[1], v[2]};
}

// --set NAME=VALUE, each through the parameter table (an integral value sets an int parameter).
void apply_sets(hs::Settings& settings, const std::vector<std::string>& sets) {
  for (const std::string& kv : sets) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos) hs::fail(hs::Status::InvalidArgument, "--set expects NAME=VALUE, got '" + kv + "'");
    char* end = nullptr;
    const std::string value = kv.substr(eq + 1);
    double v = std::strtod(value.c_str(), &end);
    const bool named = (value.empty() || *end) && hs::choice_value(hs::settings_param(kv.substr(0, eq)), value, v);
    if (!named && (value.empty() || *end))
      hs::fail(hs::Status::InvalidArgument, "--set " + kv + ": value is not a number" +
                                                (hs::settings_param(kv.substr(0, eq)).choices
                                                     ? std::string(" or one of ") + hs::settings_param(kv.substr(0, eq)).choices
                                                     : std::string()));
    hs::set_param(settings, kv.substr(0, eq), v, v == std::floor(v));
  }
}

// A method to evaluate with the settings it is built with, reported under `label`.
struct Variant {
  std::string label;
  hs::Method method;
  hs::Settings settings;
};

struct Loaded {
  std::vector<hs::Strands> hair;
  hs::Light light;
  hs::Settings settings;
  std::vector<hs::Method> methods;
  std::vector<Variant> variants;  // eval: --methods with the common settings, then each --variant
  std::vector<glm::vec3> samples;  // receivers: segment midpoints of every strand (or --receivers)
  size_t kept_samples = 0;         // --split-receivers: samples [0, kept) are on kept strands, the rest
                                   // on strands left out of the maps
  std::vector<glm::vec3> fit_points;
  size_t segments = 0;
  std::shared_ptr<hs::Backend> backend;
};

// Every other strand (0, 2, 4, ...) of `s`, per-point attributes with them; `odd` gets the others.
void split_strands(const hs::Strands& s, hs::Strands& even, hs::Strands& odd) {
  for (size_t k = 0; k < s.strand_count(); ++k) {
    hs::Strands& dst = k % 2 ? odd : even;
    for (uint32_t i = s.offsets[k]; i < s.offsets[k + 1]; ++i) {
      dst.points.push_back(s.points[i]);
      dst.radius.push_back(s.radius[i]);
      dst.opacity.push_back(s.opacity[i]);
      if (!s.color.empty()) dst.color.push_back(s.color[i]);
    }
    dst.offsets.push_back(uint32_t(dst.points.size()));
  }
}

void add_midpoints(const hs::Strands& s, std::vector<glm::vec3>& out) {
  for (size_t k = 0; k + 1 < s.offsets.size(); ++k)
    for (uint32_t i = s.offsets[k]; i + 1 < s.offsets[k + 1]; ++i) out.push_back(0.5f * (s.points[i] + s.points[i + 1]));
}

// X Y Z triples, whitespace- or comma-separated.
std::vector<glm::vec3> load_points(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "r");
  if (!f) hs::fail(hs::Status::InvalidArgument, "--receivers: cannot open '" + path + "'");
  std::vector<float> v;
  std::string token;
  for (int c = std::fgetc(f);; c = std::fgetc(f)) {
    if (c == EOF || std::isspace(c) || c == ',') {
      if (!token.empty()) {
        char* end = nullptr;
        const float x = std::strtof(token.c_str(), &end);
        if (*end || !std::isfinite(x)) {
          std::fclose(f);
          hs::fail(hs::Status::InvalidArgument, "--receivers " + path + ": '" + token + "' is not a finite number");
        }
        v.push_back(x);
        token.clear();
      }
      if (c == EOF) break;
    } else {
      token.push_back(char(c));
    }
  }
  std::fclose(f);
  if (v.empty() || v.size() % 3)
    hs::fail(hs::Status::InvalidArgument, "--receivers " + path + ": expected X Y Z triples, got " +
                                              std::to_string(v.size()) + " numbers");
  std::vector<glm::vec3> p(v.size() / 3);
  for (size_t i = 0; i < p.size(); ++i) p[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  return p;
}

Loaded load(const Inputs& in) {
  Loaded L;
  hs::io::HairLoadOptions opt;
  opt.up = in.up == "z" ? hs::io::UpAxis::Z : hs::io::UpAxis::Y;
  opt.default_radius = in.radius;
  opt.default_opacity = in.opacity;
  for (const std::string& f : in.hair_files) L.hair.push_back(hs::io::load_hair_file(f, opt));
  if (!in.view_fit_span.empty()) {
    const glm::vec3 span = parse_vec3(in.view_fit_span, "--view-fit-span");
    for (const hs::Strands& s : L.hair)
      for (const glm::vec3& p : s.points) L.fit_points.push_back(p), L.fit_points.push_back(p + span);
  }
  if (!in.hair_offset.empty()) {
    const glm::vec3 offset = parse_vec3(in.hair_offset, "--hair-offset");
    for (hs::Strands& s : L.hair)
      for (glm::vec3& p : s.points) p += offset;
  }
  hs::set_param(L.settings, "shadow_resolution", in.shadow_res, true);
  apply_sets(L.settings, in.sets);
  if (!in.light_pos.empty()) {
    L.light.type = hs::LightType::Point;
    L.light.position = parse_vec3(in.light_pos, "--light-pos");
  } else {
    L.light.type = hs::LightType::Sun;
    L.light.direction = parse_vec3(in.light_dir.empty() ? "0.4,0.3,-1" : in.light_dir, "--light-dir");
    if (glm::length(L.light.direction) == 0.0f) hs::fail(hs::Status::InvalidArgument, "--light-dir must be non-zero");
  }
  L.methods = hs::parse_method_list(in.methods);
  if (in.methods_given || in.variants.empty())
    for (hs::Method m : L.methods) L.variants.push_back({hs::method_name(m), m, L.settings});
  for (const std::string& spec : in.variants) {
    const size_t eq = spec.find('='), colon = spec.find(':', eq == std::string::npos ? 0 : eq);
    if (eq == std::string::npos || eq == 0)
      hs::fail(hs::Status::InvalidArgument, "--variant expects LABEL=METHOD[:NAME=VALUE,...], got '" + spec + "'");
    Variant v{spec.substr(0, eq), hs::parse_method(spec.substr(eq + 1, colon == std::string::npos ? colon : colon - eq - 1)),
              L.settings};
    if (colon != std::string::npos) {
      std::vector<std::string> sets;
      std::stringstream ss(spec.substr(colon + 1));
      for (std::string kv; std::getline(ss, kv, ',');)
        if (!kv.empty()) sets.push_back(kv);
      apply_sets(v.settings, sets);
      // The exact reference is built once with the common settings: a variant must see the same hair.
      const hs::Settings& c = L.settings;
      const hs::Settings& o = v.settings;
      if (o.shadow_resolution != c.shadow_resolution || o.kernel_width != c.kernel_width ||
          o.receiver_bias != c.receiver_bias || o.opacity_scale != c.opacity_scale)
        hs::fail(hs::Status::InvalidArgument, "--variant " + spec + ": shadow_resolution, kernel_width, receiver_bias "
                                              "and opacity_scale are shared with the exact reference; use --set");
    }
    for (const Variant& other : L.variants)
      if (other.label == v.label) hs::fail(hs::Status::InvalidArgument, "--variant: label '" + v.label + "' used twice");
    L.variants.push_back(std::move(v));
  }
  L.backend = hs::create_backend(in.backend);
  if (in.split_receivers) {
    if (!in.receivers_file.empty())
      hs::fail(hs::Status::InvalidArgument, "--split-receivers and --receivers exclude each other");
    std::vector<hs::Strands> kept, left_out;
    for (const hs::Strands& s : L.hair) {
      kept.emplace_back(), left_out.emplace_back();
      split_strands(s, kept.back(), left_out.back());
      add_midpoints(kept.back(), L.samples);
    }
    L.kept_samples = L.samples.size();
    for (const hs::Strands& s : left_out) add_midpoints(s, L.samples);
    L.hair = std::move(kept);
  } else if (in.receivers_file.empty()) {
    for (const hs::Strands& s : L.hair) add_midpoints(s, L.samples);
  } else {
    L.samples = load_points(in.receivers_file);
  }
  for (const hs::Strands& s : L.hair) L.segments += s.segment_count();
  return L;
}

hs::VisibilityMap build(const Loaded& L, hs::Method m, const hs::Settings* settings = nullptr) {
  hs::BuildRequest req;
  for (const hs::Strands& s : L.hair) req.hair.push_back(&s);
  req.light = L.light;
  req.settings = settings ? *settings : L.settings;
  req.method = m;
  req.fit_points = L.fit_points;
  return L.backend->build_visibility(req);
}

std::string describe(const Loaded& L, const hs::VisibilityMap& map) {
  std::ostringstream o;
  o << L.hair.size() << " hair file(s), " << L.segments << " segments; " << map.view.describe() << "; "
    << (L.light.type == hs::LightType::Sun ? "sun" : "point") << " light; K=" << L.settings.clusters
    << ", kernel " << L.settings.kernel_width << " texels; " << L.backend->name() << " backend";
  return o.str();
}

// ---- eval ----------------------------------------------------------------------------------------
struct Errors {
  double mae = 0.0, rmse = 0.0, max = 0.0;
};
Errors errors(const std::vector<float>& v, const std::vector<float>& ref, size_t begin, size_t end) {
  Errors e;
  double sum = 0.0, sum2 = 0.0;
  for (size_t i = begin; i < end; ++i) {
    const double d = std::fabs(double(v[i]) - double(ref[i]));
    sum += d, sum2 += d * d, e.max = std::max(e.max, d);
  }
  const double n = double(std::max<size_t>(1, end - begin));
  e.mae = sum / n, e.rmse = std::sqrt(sum2 / n);
  return e;
}

double mean(const std::vector<float>& v, size_t begin, size_t end) {
  double sum = 0.0;
  for (size_t i = begin; i < end; ++i) sum += v[i];
  return sum / double(std::max<size_t>(1, end - begin));
}

// A float32 .npy (NumPy's format 1.0), C order, shape (rows, cols).
void write_npy(const std::string& path, const std::vector<float>& data, size_t rows, size_t cols) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(rows) + ", " +
                       std::to_string(cols) + "), }";
  header.append(63 - (10 + header.size()) % 64, ' ').push_back('\n');  // 10 magic bytes; 64-byte aligned
  std::string bytes = std::string("\x93NUMPY\x01\x00", 8);
  bytes.push_back(char(header.size() & 0xff)), bytes.push_back(char(header.size() >> 8));
  bytes += header;
  bytes.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(float));  // little-endian hosts
  hs::io::write_file_atomically("--dump-v", path, bytes.data(), bytes.size());
}

// --dump-texel: the texel's fragments from the exact map (depth, b, T after it), then per method its
// T(s) on a grid over the fragments' depth range and a fifth of it either side, and its texel data.
struct TexelDump {
  int x = 0, y = 0, resolution = 0;
  std::vector<float> s;
  nlohmann::ordered_json json;

  TexelDump(const Inputs& in, const hs::VisibilityMap& exact) : resolution(exact.resolution) {
    const int R = resolution;
    if (in.texel.empty()) {
      uint32_t most = 0;
      for (int t = 0; t < R * R; ++t) {
        const uint32_t n = exact.exact_offsets[size_t(t) + 1] - exact.exact_offsets[size_t(t)];
        if (n > most) most = n, x = t % R, y = t / R;
      }
    } else {
      char comma = 0;
      std::stringstream ss(in.texel);
      if (!(ss >> x >> comma >> y) || comma != ',' || !(ss >> std::ws).eof() || x < 0 || y < 0 || x >= R || y >= R)
        hs::fail(hs::Status::InvalidArgument, "--texel must be X,Y inside the " + std::to_string(R) + "^2 map, got '" +
                                                  in.texel + "'");
    }
    const size_t t = texel();
    const uint32_t begin = exact.exact_offsets[t], end = exact.exact_offsets[t + 1];
    json["texel"] = {x, y};
    json["resolution"] = R;
    json["fragment_columns"] = {"depth", "b", "T_after"};
    json["fragments"] = nlohmann::ordered_json::array();
    float prev = 0.0f;
    for (uint32_t i = begin; i < end; ++i) {
      json["fragments"].push_back({exact.exact_depth[i], exact.exact_optical_depth[i] - prev, exact.exact_optical_depth[i]});
      prev = exact.exact_optical_depth[i];
    }
    const float lo = begin < end ? exact.exact_depth[begin] : 0.0f, hi = begin < end ? exact.exact_depth[end - 1] : 1.0f;
    const float pad = 0.2f * std::max(hi - lo, 1e-3f);
    const int n = 801;
    for (int i = 0; i < n; ++i) s.push_back(lo - pad + (hi - lo + 2.0f * pad) * float(i) / float(n - 1));
    json["s"] = s;
  }
  size_t texel() const { return size_t(y) * size_t(resolution) + size_t(x); }
  void add(const std::string& label, const hs::VisibilityMap& map) {
    std::vector<float> T;
    for (float si : s) T.push_back(map.texel_optical_depth(x, y, si));
    nlohmann::ordered_json jm;
    jm["T"] = T;
    jm["layers"] = map.layers;
    if (map.stride > 0)
      jm["texel_data"] = std::vector<float>(map.texels.data() + texel() * size_t(map.stride),
                                            map.texels.data() + (texel() + 1) * size_t(map.stride));
    json["methods"][label] = jm;
  }
};

int run_eval(const Inputs& in) {
  const Loaded L = load(in);
  const hs::VisibilityMap exact = build(L, hs::Method::Exact);
  const size_t n = L.samples.size();
  const bool split = in.split_receivers;
  std::vector<float> v_exact(n), v(n);
  exact.transmittance(L.samples.data(), n, v_exact.data());
  std::vector<float> dump;  // --dump-v rows
  if (!in.dump_v.empty()) dump = v_exact;
  std::unique_ptr<TexelDump> texel_dump;
  if (!in.dump_texel.empty()) texel_dump = std::make_unique<TexelDump>(in, exact);

  nlohmann::ordered_json out;
  if (!in.json) {
    std::printf("%s\n", describe(L, exact).c_str());
    if (split)
      std::printf("maps from even strands; %zu receivers on them, %zu on the left-out strands; mean exact "
                  "transmittance %.4f / %.4f\n\n",
                  L.kept_samples, n - L.kept_samples, mean(v_exact, 0, L.kept_samples), mean(v_exact, L.kept_samples, n));
    else
      std::printf("%zu receivers (%s); mean exact transmittance %.4f\n\n", n,
                  in.receivers_file.empty() ? "segment midpoints" : in.receivers_file.c_str(), mean(v_exact, 0, n));
    if (split)
      std::printf("%-10s %10s %10s %10s %10s %7s %10s\n", "method", "mae", "mae kept", "mae left", "bytes/tex",
                  "passes", "build ms");
    else
      std::printf("%-10s %10s %10s %10s %10s %7s %10s\n", "method", "mae", "rmse", "max", "bytes/tex", "passes",
                  "build ms");
  }
  for (const Variant& var : L.variants) {
    const hs::Method m = var.method;
    const char* label = var.label.c_str();
    const hs::VisibilityMap map = m == hs::Method::Exact ? hs::VisibilityMap(exact) : build(L, m, &var.settings);
    map.transmittance(L.samples.data(), n, v.data());
    const Errors all = errors(v, v_exact, 0, n);
    const Errors kept = errors(v, v_exact, 0, L.kept_samples), left = errors(v, v_exact, L.kept_samples, n);
    if (!in.dump_v.empty()) dump.insert(dump.end(), v.begin(), v.end());
    if (in.json) {
      nlohmann::ordered_json& j = out[label];
      j = {{"mae", all.mae},
           {"rmse", all.rmse},
           {"max", all.max},
           {"bytes_per_texel", map.stats.bytes_per_texel},
           {"passes", map.stats.geometry_passes},
           {"build_ms", map.stats.build_ms}};
      if (split) {
        j["mae_kept"] = kept.mae, j["rmse_kept"] = kept.rmse;
        j["mae_left_out"] = left.mae, j["rmse_left_out"] = left.rmse;
      }
    } else if (split) {
      std::printf("%-10s %10.5f %10.5f %10.5f %10.1f %7d %10.2f\n", label, all.mae, kept.mae, left.mae,
                  map.stats.bytes_per_texel, map.stats.geometry_passes, map.stats.build_ms);
    } else {
      std::printf("%-10s %10.5f %10.5f %10.5f %10.1f %7d %10.2f\n", label, all.mae, all.rmse, all.max,
                  map.stats.bytes_per_texel, map.stats.geometry_passes, map.stats.build_ms);
    }
    if (texel_dump) texel_dump->add(label, map);
  }
  if (!in.dump_v.empty()) {
    write_npy(in.dump_v, dump, 1 + L.variants.size(), n);
    if (!in.json) std::printf("wrote %s: V of exact, then each method above, per receiver\n", in.dump_v.c_str());
  }
  if (!in.dump_texel.empty()) {
    const std::string text = texel_dump->json.dump() + "\n";
    hs::io::write_file_atomically("--dump-texel", in.dump_texel, text.data(), text.size());
    if (!in.json) std::printf("wrote %s\n", in.dump_texel.c_str());
  }
  if (in.json) {
    if (split) out["_receivers"] = {{"kept", L.kept_samples}, {"left_out", n - L.kept_samples},
                                    {"mean_exact_kept", mean(v_exact, 0, L.kept_samples)},
                                    {"mean_exact_left_out", mean(v_exact, L.kept_samples, n)}};
    else out["_receivers"] = {{"count", n}, {"mean_exact", mean(v_exact, 0, n)}};
    out["_view"] = {{"describe", exact.view.describe()}, {"perspective", exact.view.perspective()},
                    {"texels_per_unit", exact.view.scale()}, {"resolution", exact.resolution}};
    if (!in.dump_v.empty()) {
      std::vector<std::string> rows{"exact"};
      for (const Variant& var : L.variants) rows.push_back(var.label);
      out["_dump_v_rows"] = rows;
    }
    std::cout << out.dump(2) << std::endl;
  }
  return 0;
}

// ---- bench ---------------------------------------------------------------------------------------
struct Spread {
  double median, min, max;
};
Spread spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const double med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  return {med, v.front(), v.back()};
}

int run_bench(const Inputs& in, int repeats, int warmup) {
  Loaded L = load(in);
  if (std::find(L.methods.begin(), L.methods.end(), hs::Method::Depth) == L.methods.end())
    L.methods.push_back(hs::Method::Depth);  // the denominator of every ratio
  // Per method and repeat: the wall time of the build as a caller waits for it (allocation
  // included), the sum of its pass timers, and per pass name its ms and core ms.
  struct PassSeries {
    std::string name;
    std::vector<double> ms, core_ms;
  };
  std::map<hs::Method, std::vector<double>> walls, sums;
  std::map<hs::Method, std::vector<PassSeries>> passes;
  std::map<hs::Method, uint64_t> fragments;
  std::map<hs::Method, int> rasterizations;
  std::map<hs::Method, uint64_t> scratch_bytes, peak_bytes, fallback_tiles;
  std::map<hs::Method, hs::BlockStats> block_stats;  // the last repeat's (a device tile program's)
  std::string header;
  for (int r = -warmup; r < repeats; ++r) {
    // Round-robin over methods so that drift in machine load hits every method alike.
    for (hs::Method m : L.methods) {
      const auto t0 = hs::Clock::now();
      const hs::VisibilityMap map = build(L, m);
      const double wall = hs::ms_since(t0);
      if (header.empty()) header = describe(L, map);
      if (r < 0) continue;
      walls[m].push_back(wall);
      sums[m].push_back(map.stats.build_ms);
      fragments[m] = map.stats.fragments;
      rasterizations[m] = map.stats.rasterizations;
      scratch_bytes[m] = map.stats.scratch_bytes;
      peak_bytes[m] = map.stats.peak_bytes;
      fallback_tiles[m] = map.stats.fallback_tiles;
      block_stats[m] = map.stats.block_stats;
      auto& p = passes[m];
      if (p.empty())
        for (const hs::PassTiming& t : map.stats.passes) p.push_back({t.name, {}, {}});
      for (size_t i = 0; i < map.stats.passes.size() && i < p.size(); ++i) {
        p[i].ms.push_back(map.stats.passes[i].ms);
        p[i].core_ms.push_back(map.stats.passes[i].core_ms);
      }
    }
  }
  const double depth_median = spread(walls[hs::Method::Depth]).median;
  nlohmann::ordered_json out;
  if (!in.json) {
    std::printf("%s\n%d repeats (+%d warm-up), round-robin; median [min, max] ms; \"= wall\" is the build as the "
                "caller waits for it, allocation included; core ns/frag = core ms x 1e6 / fragments\n\n",
                header.c_str(), repeats, warmup);
    std::printf("%-10s %-22s %10s %10s %10s %10s %12s\n", "method", "pass", "median", "min", "max", "x depth",
                "core ns/frag");
  }
  for (hs::Method m : L.methods) {
    const Spread total = spread(walls[m]);
    const Spread pass_sum = spread(sums[m]);
    const double ratio = total.median / depth_median;
    const double frags = double(std::max<uint64_t>(1, fragments[m]));
    if (in.json) {
      nlohmann::ordered_json jp = nlohmann::ordered_json::array();
      for (const PassSeries& ps : passes[m]) {
        const Spread s = spread(ps.ms);
        const double core = spread(ps.core_ms).median;
        jp.push_back({{"name", ps.name}, {"median_ms", s.median}, {"min_ms", s.min}, {"max_ms", s.max},
                      {"core_ms", core}, {"core_ns_per_fragment", core * 1e6 / frags}});
      }
      out[hs::method_name(m)] = {{"median_ms", total.median},     {"min_ms", total.min},
                                 {"max_ms", total.max},           {"passes_median_ms", pass_sum.median},
                                 {"ratio_to_depth", ratio},       {"repeats", repeats},
                                 {"fragments", fragments[m]},     {"rasterizations", rasterizations[m]},
                                 {"scratch_bytes", scratch_bytes[m]}, {"peak_bytes", peak_bytes[m]},
                                 {"fallback_tiles", fallback_tiles[m]},
                                 {"blocks", {{"peak_fragments", block_stats[m].peak_fragments},
                                             {"shared", block_stats[m].shared_blocks},
                                             {"spilled", block_stats[m].spilled_blocks},
                                             {"rewalked", block_stats[m].rewalked_blocks},
                                             {"spill_bytes", block_stats[m].spill_bytes},
                                             {"spill_capacity_bytes", block_stats[m].spill_capacity_bytes},
                                             {"spill_wanted_bytes", block_stats[m].spill_wanted_bytes}}},
                                 {"passes", jp}};
    } else {
      for (const PassSeries& ps : passes[m]) {
        const Spread s = spread(ps.ms);
        const double core = spread(ps.core_ms).median;
        if (core > 0.0)
          std::printf("%-10s %-22s %10.2f %10.2f %10.2f %10s %12.2f\n", hs::method_name(m), ps.name.c_str(), s.median,
                      s.min, s.max, "", core * 1e6 / frags);
        else
          std::printf("%-10s %-22s %10.2f %10.2f %10.2f\n", hs::method_name(m), ps.name.c_str(), s.median, s.min, s.max);
      }
      std::printf("%-10s %-22s %10.2f %10.2f %10.2f\n", hs::method_name(m), "= passes", pass_sum.median, pass_sum.min,
                  pass_sum.max);
      std::printf("%-10s %-22s %10.2f %10.2f %10.2f %10.2f\n", hs::method_name(m), "= wall", total.median,
                  total.min, total.max, ratio);
      const hs::BlockStats& b = block_stats[m];
      if (b.shared_blocks + b.spilled_blocks + b.rewalked_blocks != 0)
        std::printf("%-10s 8x8 blocks: %llu in shared memory, %llu spilled (%.1f MiB), %llu re-walked; fullest %llu "
                    "fragments\n",
                    hs::method_name(m), (unsigned long long)b.shared_blocks, (unsigned long long)b.spilled_blocks,
                    double(b.spill_bytes) / double(1 << 20), (unsigned long long)b.rewalked_blocks,
                    (unsigned long long)b.peak_fragments);
      std::printf("\n");
    }
  }
  if (in.json) std::cout << out.dump(2) << std::endl;
  return 0;
}

// ---- render and export-deep ----------------------------------------------------------------------
struct SceneInputs {
  std::string scene;
  std::string out, png, visibility_png;
  std::string method, oit;
  int width = 0, height = 0, shadow_res = 0;
  std::vector<std::string> sets;
  bool oit_error = false;
  bool cpu_error = false;
  int repeats = 1;
  bool forget_kept = false;  // render --repeats: each frame without the last one's kept light setups
  bool json = false;
  int light = 0;
  std::string backend = "cpu";
};

hs::io::SceneFile load_scene(const SceneInputs& in) {
  hs::io::SceneFile f = hs::io::load_scene_file(in.scene);
  if (!in.method.empty()) {
    hs::parse_method(in.method);
    f.render.method = in.method;
  }
  if (!in.oit.empty()) f.render.oit = in.oit;
  if (in.width) f.render.width = in.width;
  if (in.height) f.render.height = in.height;
  if (in.shadow_res) hs::set_param(f.settings, "shadow_resolution", in.shadow_res, true);
  apply_sets(f.settings, in.sets);
  return f;
}

// ---- render --------------------------------------------------------------------------------------
// Mean, RMS and max |difference| of two renders' linear premultiplied RGBA over the channel values
// covered in either.
struct ImageError {
  double mae = 0.0, rms = 0.0, max = 0.0;
  size_t values = 0;
};

ImageError image_error(const hs::render::RenderOutput& a, const hs::render::RenderOutput& b) {
  ImageError e;
  double sum = 0.0, sum2 = 0.0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    if (b.rgba[i - i % 4 + 3] <= 0.0f && a.rgba[i - i % 4 + 3] <= 0.0f) continue;  // background
    const double d = std::fabs(double(a.rgba[i]) - double(b.rgba[i]));
    sum += d, sum2 += d * d, e.max = std::max(e.max, d), ++e.values;
  }
  e.mae = e.values ? sum / double(e.values) : 0.0;
  e.rms = e.values ? std::sqrt(sum2 / double(e.values)) : 0.0;
  return e;
}

// The EXR, and the PNG previews asked for.
void write_render_files(const SceneInputs& in, const hs::io::SceneFile& f, const hs::render::RenderOutput& out,
                        double frame_ms) {
  std::vector<hs::io::ExrAttribute> attrs = {
      {"hairshadow/version", std::string(HS_VERSION_STRING)},
      {"hairshadow/scene", in.scene},
      {"hairshadow/method", f.render.method},
      {"hairshadow/oit", f.render.oit},
      {"hairshadow/shadow_resolution", f.settings.shadow_resolution},
      {"hairshadow/clusters", f.settings.clusters},
      {"hairshadow/frame_ms", frame_ms}};
  hs::io::write_exr(in.out, hs::render::render_image(out, attrs));
  if (!in.png.empty()) hs::io::write_png_preview(in.png, out.width, out.height, out.rgba.data());
  if (!in.visibility_png.empty()) {
    // The HairVisibility AOV as grey over black: white is unshadowed, where anything was drawn.
    std::vector<float> grey(out.rgba.size());
    for (size_t i = 0; i < out.visibility.size(); ++i) {
      const float a = out.rgba[4 * i + 3];
      grey[4 * i] = grey[4 * i + 1] = grey[4 * i + 2] = out.visibility[i] * a;
      grey[4 * i + 3] = 1.0f;
    }
    hs::io::write_png_preview(in.visibility_png, out.width, out.height, grey.data());
  }
}

// The frame's report: into `j` with --json, else printed.
void report_render(const SceneInputs& in, const hs::io::SceneFile& f, const hs::Backend& backend,
                   const hs::render::RenderOutput& out, const std::vector<double>& frames_ms, nlohmann::ordered_json& j) {
  const double frame_ms = frames_ms.back();
  if (in.json) {
    j["width"] = out.width, j["height"] = out.height, j["lights"] = f.scene.lights.size();
    j["method"] = f.render.method, j["oit"] = f.render.oit, j["shadow_resolution"] = f.settings.shadow_resolution;
    j["backend"] = backend.name();
    j["camera_backend"] = out.camera_backend;
    j["frame_ms"] = frame_ms, j["shadow_ms"] = out.shadow_ms, j["camera_ms"] = out.camera_ms;
    if (in.repeats > 1) j["frames_ms"] = frames_ms;
    j["camera_fragments"] = out.camera_stats.fragments;
    for (const hs::render::RenderTiming& t : out.timings) j["timings_ms"][t.name] = t.ms;
    for (const hs::BuildStats& s : out.shadow_stats) {
      nlohmann::ordered_json passes;
      for (const hs::PassTiming& p : s.passes) passes[p.name] = p.ms;
      j["shadow_passes_ms"].push_back(passes);
    }
    return;
  }
  std::printf("%s: %dx%d, %zu light(s), method %s, shadow %d^2 on the %s backend (camera view: %s), OIT %s\n",
              in.scene.c_str(), out.width, out.height, f.scene.lights.size(), f.render.method.c_str(),
              f.settings.shadow_resolution, backend.name(), out.camera_backend.c_str(), f.render.oit.c_str());
  for (const hs::render::RenderTiming& t : out.timings) std::printf("  %-28s %9.2f ms\n", t.name.c_str(), t.ms);
  std::printf("  %-28s %9.2f ms\n  %-28s %9.2f ms\n  %-28s %9.2f ms\n", "= shadow maps", out.shadow_ms,
              "= camera view", out.camera_ms, "= frame", frame_ms);
  std::printf("wrote %s%s%s\n", in.out.c_str(), in.png.empty() ? "" : " and ", in.png.c_str());
}

// --oit-error: the frame against the sorted reference on the same backend.
void report_oit_error(const SceneInputs& in, const hs::io::SceneFile& f, hs::Backend& backend,
                      const hs::render::RenderOutput& out, nlohmann::ordered_json& j) {
  hs::RenderSettings sorted = f.render;
  sorted.oit = "sorted";
  const hs::render::RenderOutput ref = hs::render::render(f.scene, sorted, f.settings, backend);
  const ImageError e = image_error(out, ref);
  if (in.json) {
    j["oit_error"] = {{"mae", e.mae}, {"rmse", e.rms}, {"max", e.max}, {"values", e.values},
                      {"sorted_camera_ms", ref.camera_ms}};
    return;
  }
  std::printf("OIT error of '%s' against the sorted reference over %zu covered channel values: mean %.5f, rms "
              "%.5f, max %.5f (linear premultiplied RGBA); sorted camera view %.1f ms\n",
              f.render.oit.c_str(), e.values, e.mae, e.rms, e.max, ref.camera_ms);
}

// --cpu-error: the frame against the CPU backend's.
void report_cpu_error(const SceneInputs& in, const hs::io::SceneFile& f, const hs::render::RenderOutput& out,
                      nlohmann::ordered_json& j) {
  const std::unique_ptr<hs::Backend> cpu = hs::create_backend("cpu");
  const auto t1 = std::chrono::steady_clock::now();
  const hs::render::RenderOutput ref = hs::render::render(f.scene, f.render, f.settings, *cpu);
  const double cpu_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  const ImageError e = image_error(out, ref);
  if (in.json) {
    j["cpu_error"] = {{"mae", e.mae}, {"rmse", e.rms}, {"max", e.max}, {"values", e.values},
                      {"cpu_frame_ms", cpu_ms}, {"cpu_shadow_ms", ref.shadow_ms}, {"cpu_camera_ms", ref.camera_ms}};
    for (const hs::render::RenderTiming& t : ref.timings) j["cpu_error"]["cpu_timings_ms"][t.name] = t.ms;
    return;
  }
  std::printf("difference to the CPU backend over %zu covered channel values: mean %.3g, rms %.3g, max %.3g "
              "(linear premultiplied RGBA); CPU frame %.1f ms\n",
              e.values, e.mae, e.rms, e.max, cpu_ms);
}

int run_render(const SceneInputs& in) {
  const hs::io::SceneFile f = load_scene(in);
  const std::unique_ptr<hs::Backend> backend = hs::create_backend(in.backend);
  // With --repeats the frame is rendered that many times on one backend (pipelines and device
  // built once, as in an interactive session); the last frame is written and reported.
  hs::render::RenderOutput out;
  std::vector<double> frames_ms;
  for (int r = 0; r < in.repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    if (in.forget_kept) backend->forget_kept();
    out = hs::render::render(f.scene, f.render, f.settings, *backend);
    frames_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  write_render_files(in, f, out, frames_ms.back());
  nlohmann::ordered_json j;
  report_render(in, f, *backend, out, frames_ms, j);
  if (in.oit_error) report_oit_error(in, f, *backend, out, j);
  if (in.cpu_error) report_cpu_error(in, f, out, j);
  if (in.json) std::cout << j.dump(2) << std::endl;
  return 0;
}

int run_export_deep(const SceneInputs& in) {
  const hs::io::SceneFile f = load_scene(in);
  if (in.light < 0 || size_t(in.light) >= f.scene.lights.size())
    hs::fail(hs::Status::InvalidArgument, "--light " + std::to_string(in.light) + ": the scene has " +
                                              std::to_string(f.scene.lights.size()) + " light(s)");
  hs::BuildRequest req;
  req.hair = f.scene.hair_pointers();
  req.meshes = f.scene.mesh_pointers();
  req.light = f.scene.lights[size_t(in.light)].view;
  req.settings = f.settings;
  req.method = hs::parse_method(f.render.method);
  const std::unique_ptr<hs::Backend> backend = hs::create_backend(in.backend);
  const hs::VisibilityMap map = backend->build_visibility(req);
  hs::io::write_deep_exr(in.out, hs::render::deep_visibility_image(map));
  std::printf("wrote %s: light %d, %s, %dx%d deep samples\n", in.out.c_str(), in.light, hs::method_name(map.method),
              map.resolution, map.resolution);
  return 0;
}

void add_scene_inputs(CLI::App& cmd, SceneInputs& in) {
  cmd.add_option("scene", in.scene, "Scene file (JSON, see docs/SCENE_FORMAT.md)")->required();
  cmd.add_option("-o,--output", in.out, "Output OpenEXR file")->required();
  cmd.add_option("--method", in.method, "Shadow method (overrides the scene's render.method)");
  cmd.add_option("--shadow-res", in.shadow_res, "Shadow resolution (overrides settings.shadow_resolution)");
  cmd.add_option("--set", in.sets, set_help());
  cmd.add_option("--backend", in.backend, "Build the shadow maps on: cpu, vulkan or auto")
      ->check(CLI::IsMember({"cpu", "vulkan", "auto"}));
}

}  // namespace

int main(int argc, char** argv) {
  // A file-size limit (ulimit -f) fails the write with EFBIG, reported like a full disk, instead
  // of killing the process mid-file (the default action of SIGXFSZ).
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"hairshadow: self-shadowed hair by density clustering (Mertens et al. 2004)"};
  app.require_subcommand(1);
  Inputs eval_in, bench_in;
  int repeats = 5, warmup = 1;
  CLI::App* eval = app.add_subcommand("eval", "Transmittance error of each method against the exact reference");
  add_inputs(*eval, eval_in);
  add_eval_options(*eval, eval_in);
  CLI::App* bench = app.add_subcommand("bench", "Build cost of each method, and its ratio to a depth map");
  add_inputs(*bench, bench_in);
  bench->add_option("--repeats", repeats, "Timed repeats per method")->check(CLI::Range(1, 1000));
  bench->add_option("--warmup", warmup, "Untimed repeats first")->check(CLI::Range(0, 100));
  SceneInputs render_in, deep_in;
  CLI::App* render = app.add_subcommand("render", "Render a scene file to OpenEXR (and a PNG preview)");
  add_scene_inputs(*render, render_in);
  render->add_option("--png", render_in.png, "Also write an 8-bit sRGB preview");
  render->add_option("--visibility-png", render_in.visibility_png, "Also write the HairVisibility AOV as a grey PNG");
  render->add_option("--width", render_in.width, "Image width (overrides render.width)")->check(render_range("width"));
  render->add_option("--height", render_in.height, "Image height (overrides render.height)")->check(render_range("height"));
  render->add_option("--oit", render_in.oit, "Camera-view blending: clustered, sorted, or a method name");
  render->add_flag("--oit-error", render_in.oit_error, "Also render the sorted reference and print the OIT error");
  render->add_flag("--cpu-error", render_in.cpu_error,
                   "Also render on the CPU backend and print the difference (checks a GPU backend)");
  render->add_flag("--json", render_in.json, "Print timings (and the OIT error) as one JSON object");
  render->add_flag("--forget-kept", render_in.forget_kept,
                   "With --repeats: each frame starts without what the last one kept for it (light setups, the "
                   "meshes' light depth), as when everything moved; memory stays reused");
  render->add_option("--repeats", render_in.repeats, "Render the frame this many times on one backend; report the last")
      ->check(CLI::Range(1, 1000));
  CLI::App* deep = app.add_subcommand("export-deep", "Write a light's visibility map as a deep OpenEXR image");
  add_scene_inputs(*deep, deep_in);
  deep->add_option("--light", deep_in.light, "Light index in the scene file")->required();
  CLI11_PARSE(app, argc, argv);
  try {
    eval_in.methods_given = eval->count("--methods") > 0;
    if (eval->parsed()) return run_eval(eval_in);
    if (render->parsed()) return run_render(render_in);
    if (deep->parsed()) return run_export_deep(deep_in);
    return run_bench(bench_in, repeats, warmup);
  } catch (const hs::Error& e) {
    std::fprintf(stderr, "hairshadow: error: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {  // a failed allocation (memory or address space exhausted)
    std::fprintf(stderr, "hairshadow: error: out of memory (raise the machine's limit or lower the resolution)\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hairshadow: internal error: %s\n", e.what());
    return 3;
  }
}
