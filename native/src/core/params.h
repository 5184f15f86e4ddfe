// The parameter tables: every numeric setting's name, type, default, accepted range, units and a
// one-line description, in one place. hsContextSet{Int,Float}, hsGetParameterInfo, the CLI's --set,
// the JSON scene loader, validate_settings and the renderer's range checks all read them; the
// add-on and README's "Parameters" table are generated from them through the C API.
#pragma once

#include <string>
#include <vector>

#include "core/scene.h"
#include "core/settings.h"

namespace hs {

enum class ParamType { Int, Float };

struct ParamInfo {
  const char* name;
  ParamType type;
  double default_value;     // read from a default-constructed Settings / RenderSettings
  double min, max;
  bool min_inclusive, max_inclusive;
  const char* units;        // "" when unitless
  const char* description;  // one line
  // Int parameters that are named choices: the names of min, min + 1, ..., max, '|'-separated
  // ("uniform|quantile"); nullptr otherwise. The CLI's --set takes the names too.
  const char* choices = nullptr;

  // Whether `value` is accepted. A float parameter compares as float, as it is stored.
  bool contains(double value) const;
  std::string range_text() const;  // "[1, 8]", "(0, 64]", "[0, 1)"
  // "NAME must be in RANGE[ UNITS] (got VALUE)": the one wording of a range error.
  std::string range_error(double value) const;
};

// Settings' parameters, by hsContextSet{Int,Float} name, in declaration order.
const std::vector<ParamInfo>& settings_params();
// RenderSettings' numeric fields (the HSRenderDesc fields and the scene file's "render" keys).
const std::vector<ParamInfo>& render_params();
// The entry of that name; throws InvalidArgument "unknown parameter ... (valid: ...)".
const ParamInfo& settings_param(const std::string& name);
const ParamInfo& render_param(const std::string& name);

// The value of choice `name` of `p` (ParamInfo::choices); false where `p` has no such choice.
bool choice_value(const ParamInfo& p, const std::string& name, double& value);

// Shortest text that reads back as `value`: integers without a fraction ("16777216"), else %g.
std::string number_text(double value);

// Sets `name` to `value`. `as_int` says the caller used the integer setter; an integer parameter
// refuses a fractional value. Validates the whole Settings afterwards and leaves `settings`
// unchanged on error (hs::Error InvalidArgument, naming the parameter and its range).
void set_param(Settings& settings, const std::string& name, double value, bool as_int);
double get_param(const Settings& settings, const std::string& name, bool as_int);
std::vector<std::string> param_names();

// Checks every range of `settings` against settings_params() (the API, the CLI and both
// backends). Throws InvalidArgument with ParamInfo::range_error.
void validate_settings(const Settings& settings);

// Checks RenderSettings' numeric fields against render_params(); `prefix` starts each message.
void validate_render_ranges(const RenderSettings& render, const std::string& prefix);

}  // namespace hs
