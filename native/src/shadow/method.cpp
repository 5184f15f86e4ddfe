#include "shadow/method.h"

#include <sstream>

#include "core/error.h"

namespace hs {

const std::vector<Method>& all_methods() {
  static const std::vector<Method> methods = {Method::Dc,  Method::DcFused, Method::Exact, Method::Uniform,
                                              Method::Osm, Method::Dom,     Method::Depth,
                                              Method::DcPlus};
  return methods;
}

const char* method_name(Method m) {
  switch (m) {
    case Method::Dc: return "dc";
    case Method::DcFused: return "dc-fused";
    case Method::Exact: return "exact";
    case Method::Uniform: return "uniform";
    case Method::Osm: return "osm";
    case Method::Dom: return "dom";
    case Method::Depth: return "depth";
    case Method::DcPlus: return "dc-plus";
  }
  return "?";
}

Method parse_method(const std::string& name) {
  for (Method m : all_methods())
    if (name == method_name(m)) return m;
  std::string valid;
  for (Method m : all_methods()) valid += std::string(valid.empty() ? "" : ", ") + method_name(m);
  fail(Status::InvalidArgument, "unknown shadow method '" + name + "' (valid: " + valid + ")");
}

std::vector<Method> parse_method_list(const std::string& list) {
  if (list == "all") return all_methods();
  std::vector<Method> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(parse_method(item));
  if (out.empty()) fail(Status::InvalidArgument, "empty method list");
  return out;
}

}  // namespace hs
