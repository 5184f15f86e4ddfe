#include "core/params.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.h"

namespace hs {
namespace {

// An accepted interval, written as in the messages: closed(1, 8) is [1, 8].
struct Bounds {
  double lo, hi;
  bool lo_inclusive, hi_inclusive;
};
constexpr Bounds closed(double lo, double hi) { return {lo, hi, true, true}; }
constexpr Bounds open_closed(double lo, double hi) { return {lo, hi, false, true}; }
constexpr Bounds closed_open(double lo, double hi) { return {lo, hi, true, false}; }

// A table row: the public description plus where the value lives. Defaults are read from a
// default-constructed struct, so the member initialisers stay their only statement.
template <class S>
struct Entry {
  ParamInfo info;
  int S::*i = nullptr;
  float S::*f = nullptr;
  int64_t S::*i64 = nullptr;

  double get(const S& s) const { return i ? double(s.*i) : i64 ? double(s.*i64) : double(s.*f); }
};

template <class S>
Entry<S> make(const char* name, int S::*member, Bounds b, const char* units, const char* description) {
  Entry<S> e{{name, ParamType::Int, double(S{}.*member), b.lo, b.hi, b.lo_inclusive, b.hi_inclusive, units,
              description}};
  e.i = member;
  return e;
}
// An int parameter whose values min..max are the named `choices` ("a|b|c").
template <class S>
Entry<S> make_choice(const char* name, int S::*member, int lo, int hi, const char* choices, const char* description) {
  Entry<S> e = make(name, member, closed(lo, hi), "", description);
  e.info.choices = choices;
  return e;
}
template <class S>
Entry<S> make(const char* name, int64_t S::*member, Bounds b, const char* units, const char* description) {
  Entry<S> e{{name, ParamType::Int, double(S{}.*member), b.lo, b.hi, b.lo_inclusive, b.hi_inclusive, units,
              description}};
  e.i64 = member;
  return e;
}
template <class S>
Entry<S> make(const char* name, float S::*member, Bounds b, const char* units, const char* description) {
  Entry<S> e{{name, ParamType::Float, double(S{}.*member), b.lo, b.hi, b.lo_inclusive, b.hi_inclusive, units,
              description}};
  e.f = member;
  return e;
}

const std::vector<Entry<Settings>>& settings_table() {
  using S = Settings;
  static const std::vector<Entry<S>> table = {
      make("shadow_resolution", &S::shadow_resolution, closed(kMinShadowResolution, kMaxShadowResolution), "texels",
           "Texels per side of each light's shadow map (a light may override it)"),
      make("clusters", &S::clusters, closed(1, kMaxClusters), "", "Depth clusters per texel for dc and dc-fused (K)"),
      make("uniform_bins", &S::uniform_bins, closed(1, kMaxSlices), "", "Equal depth bins per texel for uniform (N)"),
      make("osm_slices", &S::osm_slices, closed(1, kMaxSlices), "", "Slices over the casters' depth range for osm (N)"),
      make("dom_layers", &S::dom_layers, closed(1, kMaxClusters), "", "Layers behind the front depth for dom (K)"),
      make("dom_exponent", &S::dom_exponent, closed(0.1, 10.0), "",
           "Layer spacing exponent for dom (Unreal's LayerDistribution 0.5 is 3.1)"),
      make("kernel_width", &S::kernel_width, open_closed(0.0, 64.0), "texels",
           "Shadow softness: Gaussian sigma of the strand prefilter in the light view"),
      make("receiver_bias", &S::receiver_bias, closed_open(0.0, 1.0), "",
           "Pulls receivers toward the light against shadow acne (normalised light depth)"),
      make("mesh_bias", &S::mesh_bias, closed_open(0.0, 1.0), "",
           "Meshes occlude from this far behind their surface, so none shadows itself (normalised light depth)"),
      make("init_scale", &S::init_scale, open_closed(0.0, 1.0), "",
           "dc's initial cluster centres scaled toward the nearest depth (the paper's variant: 0.25)"),
      make("occ_words", &S::occ_words, closed(1, kMaxOccWords), "",
           "Occupancy bits per texel over its depth range for occ, in words of 32 (8 = 256 bits)"),
      make("occ_slabs", &S::occ_slabs, closed(1, kMaxOccSlabs), "", "Slabs of optical depth per texel for occ"),
      make("occ_threshold", &S::occ_threshold, open_closed(0.0, 1.0), "",
           "occ: a fragment sets its bit when its b exceeds this fraction of the texel's largest b"),
      make("avsm_nodes", &S::avsm_nodes, closed(2, kMaxAvsmNodes), "", "Nodes of each texel's curve for avsm"),
      make("moment_pairs", &S::moment_pairs, closed(2, kMaxMomentPairs), "",
           "Power moments of depth besides the zeroth for moments, in pairs (2, 3, 4 = 4, 6, 8 moments)"),
      make("moment_bias", &S::moment_bias, closed(0.0, 0.1), "",
           "moments: weight of MBOIT's bias vector blended into the moments (against ill-conditioning)"),
      make("moment_overestimation", &S::moment_overestimation, closed(0.0, 1.0), "",
           "moments: 0 takes the lower bound of the optical depth, 1 the upper (MBOIT's beta)"),
      make("fom_coefficients", &S::fom_coefficients, closed(1, kMaxFomCoefficients), "",
           "Fourier terms per texel besides the constant one for fom"),
      make("dcplus_clusters", &S::dcplus_clusters, closed(1, kMaxClusters), "", "Depth clusters per texel for dc-plus (K)"),
      make_choice("dcplus_init", &S::dcplus_init, 0, 1, "uniform|quantile",
                  "dc-plus initial centres: 0 uniform cells (the paper), 1 quantiles of the texel's optical weight"),
      make("dcplus_init_slices", &S::dcplus_init_slices, closed(4, kMaxInitSlices), "",
           "Global-depth histogram slices gathered in dc-plus's depth-range pass for the quantile centres"),
      make("dcplus_lloyd_steps", &S::dcplus_lloyd_steps, closed(1, 3), "",
           "dc-plus k-means (Lloyd) steps, one geometry pass each"),
      make_choice("dcplus_reconstruction", &S::dcplus_reconstruction, 0, 1, "ramp|gaussian",
                  "dc-plus clusters as 0 the paper's ramp over mu +- sqrt(3) sigma (a histogram pass more), "
                  "1 Gaussian CDFs"),
      make_choice("dcplus_storage", &S::dcplus_storage, 0, 1, "fp32|q16",
                  "dc-plus texels in 0 fp32, 1 16 bits (unorm16 mean and spread in the texel's range, fp16 weight)"),
      make_choice("dcplus_occupancy", &S::dcplus_occupancy, 0, 2, "none|bits64|bits64_front",
                  "dc-plus occupancy bits masking its clusters: 0 none, 1 64 equal cells over the texel's depth "
                  "range, 2 64 cells widening toward the back (1/3 to 5/3 of equal)"),
      make("opacity_scale", &S::opacity_scale, closed(0.0, 1000.0), "", "Multiplies every strand's opacity"),
      make("resolve_cutoff", &S::resolve_cutoff, closed(0.0, 14.0), "",
           "Camera view: hair fragments deeper than this optical depth from the camera are not shaded (each can "
           "change its pixel by at most exp(-cutoff) of the colour range); 0 = off, every fragment"),
      make("threads", &S::threads, closed(0, 1024), "", "Worker threads, 0 = all cores; results never depend on it"),
      make("memory_limit_mb", &S::memory_limit_mb, closed(16, double(int64_t(1) << 24)), "MB",
           "A build or frame whose buffers would exceed this is refused"),
  };
  return table;
}

const std::vector<Entry<RenderSettings>>& render_table() {
  using R = RenderSettings;
  static const std::vector<Entry<R>> table = {
      make("width", &R::width, closed(1, 16384), "pixels", "Image width"),
      make("height", &R::height, closed(1, 16384), "pixels", "Image height"),
      make("camera_filter", &R::camera_filter, open_closed(0.0, 8.0), "pixels",
           "Strand prefilter sigma in the camera view (antialiasing)"),
      make("oit_clusters", &R::oit_clusters, closed(1, kMaxClusters), "",
           "Eye-space clusters per pixel for clustered blending"),
      make("ambient", &R::ambient, closed(0.0, 10.0), "", "Fraction of the unshadowed colour added everywhere"),
  };
  return table;
}

template <class S>
std::vector<ParamInfo> infos(const std::vector<Entry<S>>& table) {
  std::vector<ParamInfo> out;
  for (const Entry<S>& e : table) out.push_back(e.info);
  return out;
}

template <class S>
const Entry<S>& find(const std::vector<Entry<S>>& table, const std::string& name) {
  for (const Entry<S>& e : table)
    if (name == e.info.name) return e;
  std::string valid;
  for (const Entry<S>& e : table) valid += std::string(valid.empty() ? "" : ", ") + e.info.name;
  fail(Status::InvalidArgument, "unknown parameter '" + name + "' (valid: " + valid + ")");
}

}  // namespace

bool ParamInfo::contains(double value) const {
  if (type == ParamType::Float) {
    const float v = float(value), lo = float(min), hi = float(max);
    return std::isfinite(v) && (min_inclusive ? v >= lo : v > lo) && (max_inclusive ? v <= hi : v < hi);
  }
  return std::isfinite(value) && (min_inclusive ? value >= min : value > min) &&
         (max_inclusive ? value <= max : value < max);
}

std::string number_text(double value) {
  char buf[32];
  if (std::isfinite(value) && value == std::floor(value) && std::fabs(value) < 1e15)
    std::snprintf(buf, sizeof buf, "%.0f", value);
  else
    std::snprintf(buf, sizeof buf, "%g", value);
  return buf;
}

std::string ParamInfo::range_text() const {
  return std::string(min_inclusive ? "[" : "(") + number_text(min) + ", " + number_text(max) +
         (max_inclusive ? "]" : ")");
}

std::string ParamInfo::range_error(double value) const {
  return std::string(name) + " must be in " + range_text() + (*units ? std::string(" ") + units : "") + " (got " +
         number_text(value) + ")";
}

const std::vector<ParamInfo>& settings_params() {
  static const std::vector<ParamInfo> params = infos(settings_table());
  return params;
}

const std::vector<ParamInfo>& render_params() {
  static const std::vector<ParamInfo> params = infos(render_table());
  return params;
}

const ParamInfo& settings_param(const std::string& name) { return find(settings_table(), name).info; }
const ParamInfo& render_param(const std::string& name) { return find(render_table(), name).info; }

void validate_settings(const Settings& s) {
  for (const Entry<Settings>& e : settings_table()) {
    const double v = e.get(s);
    if (!e.info.contains(v)) fail(Status::InvalidArgument, e.info.range_error(v));
  }
}

bool choice_value(const ParamInfo& p, const std::string& name, double& value) {
  if (!p.choices) return false;
  const std::string list = p.choices;
  size_t begin = 0;
  for (int i = 0;; ++i) {
    const size_t end = list.find('|', begin);
    if (list.compare(begin, (end == std::string::npos ? list.size() : end) - begin, name) == 0 &&
        name.size() == (end == std::string::npos ? list.size() : end) - begin) {
      value = p.min + i;
      return true;
    }
    if (end == std::string::npos) return false;
    begin = end + 1;
  }
}

void validate_render_ranges(const RenderSettings& r, const std::string& prefix) {
  for (const Entry<RenderSettings>& e : render_table()) {
    const double v = e.get(r);
    if (!e.info.contains(v)) fail(Status::InvalidArgument, prefix + e.info.range_error(v));
  }
}

void set_param(Settings& settings, const std::string& name, double value, bool as_int) {
  const Entry<Settings>& p = find(settings_table(), name);
  if (!std::isfinite(value)) fail(Status::InvalidArgument, "parameter '" + name + "' must be finite");
  Settings next = settings;
  if (p.info.type == ParamType::Int) {
    if (!as_int && value != std::floor(value))
      fail(Status::InvalidArgument, "parameter '" + name + "' is an integer; got " + std::to_string(value));
    // Checked before the conversion, which is undefined for values the member cannot hold.
    if (!p.info.contains(value)) fail(Status::InvalidArgument, p.info.range_error(value));
    if (p.i) next.*p.i = int(value);
    else next.*p.i64 = int64_t(value);
  } else {
    next.*p.f = float(value);
  }
  validate_settings(next);
  settings = next;
}

double get_param(const Settings& settings, const std::string& name, bool as_int) {
  const Entry<Settings>& p = find(settings_table(), name);
  if (as_int && p.info.type != ParamType::Int)
    fail(Status::InvalidArgument, "parameter '" + name + "' is a float; use the float getter");
  return p.get(settings);
}

std::vector<std::string> param_names() {
  std::vector<std::string> names;
  for (const ParamInfo& p : settings_params()) names.push_back(p.name);
  return names;
}

}  // namespace hs
