#include "core/params.h"

#include <cmath>

#include "core/error.h"
#include "cpu/cpu_backend.h"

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
  cpu::validate_settings(next);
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
