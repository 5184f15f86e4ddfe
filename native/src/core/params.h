// Settings by name: the one table behind hsContextSet{Int,Float} and the CLI's --set NAME=VALUE.
#pragma once

#include <string>
#include <vector>

#include "core/settings.h"

namespace hs {

// Sets `name` to `value`. `as_int` says the caller used the integer setter; an integer parameter
// refuses a fractional value. Validates the whole Settings afterwards and leaves `settings`
// unchanged on error (hs::Error InvalidArgument, naming the parameter and its range).
void set_param(Settings& settings, const std::string& name, double value, bool as_int);
double get_param(const Settings& settings, const std::string& name, bool as_int);
std::vector<std::string> param_names();

// Checks every range of `settings` (the API, the CLI and both backends). Throws InvalidArgument.
void validate_settings(const Settings& settings);

}  // namespace hs
