#include "core/params.h"

#include <cmath>

#include "core/error.h"

namespace hs {
namespace {

struct Param {
  const char* name;
  bool is_int;
  int Settings::*i;
  float Settings::*f;
  int64_t Settings::*i64;
};

const std::vector<Param>& table() {
  static const std::vector<Param> params = {
      {"shadow_resolution", true, &Settings::shadow_resolution, nullptr, nullptr},
      {"clusters", true, &Settings::clusters, nullptr, nullptr},
      {"uniform_bins", true, &Settings::uniform_bins, nullptr, nullptr},
      {"osm_slices", true, &Settings::osm_slices, nullptr, nullptr},
      {"dom_layers", true, &Settings::dom_layers, nullptr, nullptr},
      {"threads", true, &Settings::threads, nullptr, nullptr},
      {"memory_limit_mb", true, nullptr, nullptr, &Settings::memory_limit_mb},
      {"dom_exponent", false, nullptr, &Settings::dom_exponent, nullptr},
      {"kernel_width", false, nullptr, &Settings::kernel_width, nullptr},
      {"receiver_bias", false, nullptr, &Settings::receiver_bias, nullptr},
      {"mesh_bias", false, nullptr, &Settings::mesh_bias, nullptr},
      {"init_scale", false, nullptr, &Settings::init_scale, nullptr},
      {"opacity_scale", false, nullptr, &Settings::opacity_scale, nullptr},
  };
  return params;
}

const Param& find(const std::string& name) {
  for (const Param& p : table())
    if (name == p.name) return p;
  std::string valid;
  for (const Param& p : table()) valid += std::string(valid.empty() ? "" : ", ") + p.name;
  fail(Status::InvalidArgument, "unknown parameter '" + name + "' (valid: " + valid + ")");
}

}  // namespace

void validate_settings(const Settings& s) {
  const auto need = [](bool ok, const std::string& msg) {
    if (!ok) fail(Status::InvalidArgument, msg);
  };
  need(s.shadow_resolution >= kMinShadowResolution && s.shadow_resolution <= kMaxShadowResolution,
       "shadow_resolution " + std::to_string(s.shadow_resolution) + " is out of range [" +
           std::to_string(kMinShadowResolution) + ", " + std::to_string(kMaxShadowResolution) + "]");
  need(s.clusters >= 1 && s.clusters <= kMaxClusters, "clusters must be in [1, 8]");
  need(s.uniform_bins >= 1 && s.uniform_bins <= kMaxSlices, "uniform_bins must be in [1, 256]");
  need(s.osm_slices >= 1 && s.osm_slices <= kMaxSlices, "osm_slices must be in [1, 256]");
  need(s.dom_layers >= 1 && s.dom_layers <= kMaxClusters, "dom_layers must be in [1, 8]");
  need(std::isfinite(s.dom_exponent) && s.dom_exponent >= 0.1f && s.dom_exponent <= 10.0f,
       "dom_exponent must be in [0.1, 10]");
  need(std::isfinite(s.kernel_width) && s.kernel_width > 0.0f && s.kernel_width <= 64.0f,
       "kernel_width must be in (0, 64] texels");
  need(std::isfinite(s.receiver_bias) && s.receiver_bias >= 0.0f && s.receiver_bias < 1.0f,
       "receiver_bias must be in [0, 1)");
  need(std::isfinite(s.mesh_bias) && s.mesh_bias >= 0.0f && s.mesh_bias < 1.0f, "mesh_bias must be in [0, 1)");
  need(std::isfinite(s.init_scale) && s.init_scale > 0.0f && s.init_scale <= 1.0f, "init_scale must be in (0, 1]");
  need(std::isfinite(s.opacity_scale) && s.opacity_scale >= 0.0f && s.opacity_scale <= 1000.0f,
       "opacity_scale must be in [0, 1000]");
  need(s.threads >= 0 && s.threads <= 1024, "threads must be in [0, 1024]");
  need(s.memory_limit_mb >= 16 && s.memory_limit_mb <= (int64_t(1) << 24), "memory_limit_mb must be in [16, 2^24]");
}

void set_param(Settings& settings, const std::string& name, double value, bool as_int) {
  const Param& p = find(name);
  if (!std::isfinite(value)) fail(Status::InvalidArgument, "parameter '" + name + "' must be finite");
  Settings next = settings;
  if (p.is_int) {
    if (!as_int && value != std::floor(value))
      fail(Status::InvalidArgument, "parameter '" + name + "' is an integer; got " + std::to_string(value));
    if (std::fabs(value) > 9.0e15) fail(Status::InvalidArgument, "parameter '" + name + "' is out of range");
    if (p.i) {
      if (value < -2147483648.0 || value > 2147483647.0)
        fail(Status::InvalidArgument, "parameter '" + name + "' is out of range");
      next.*p.i = int(value);
    } else {
      next.*p.i64 = int64_t(value);
    }
  } else {
    next.*p.f = float(value);
  }
  validate_settings(next);
  settings = next;
}

double get_param(const Settings& settings, const std::string& name, bool as_int) {
  const Param& p = find(name);
  if (as_int && !p.is_int) fail(Status::InvalidArgument, "parameter '" + name + "' is a float; use the float getter");
  if (p.i) return settings.*p.i;
  if (p.i64) return double(settings.*p.i64);
  return settings.*p.f;
}

std::vector<std::string> param_names() {
  std::vector<std::string> names;
  for (const Param& p : table()) names.push_back(p.name);
  return names;
}

}  // namespace hs
