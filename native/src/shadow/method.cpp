#include "shadow/method.h"

#include <algorithm>
#include <sstream>

#include "core/error.h"

namespace hs {

const std::vector<Method>& all_methods() {
  static const std::vector<Method> methods = {Method::Dc,  Method::DcFused, Method::Exact, Method::Uniform,
                                              Method::Osm, Method::Dom,     Method::Depth,
                                              Method::DcPlus};
  return methods;
}

const std::vector<Method>& baseline_methods() {
  static const std::vector<Method> methods = {Method::Occ, Method::Avsm, Method::Moments, Method::Fom};
  return methods;
}

bool is_baseline(Method m) {
  return std::find(baseline_methods().begin(), baseline_methods().end(), m) != baseline_methods().end();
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
    case Method::Occ: return "occ";
    case Method::Avsm: return "avsm";
    case Method::Moments: return "moments";
    case Method::Fom: return "fom";
    case Method::DcPlus: return "dc-plus";
  }
  return "?";
}

Method parse_method(const std::string& name) {
  for (const std::vector<Method>* list : {&all_methods(), &baseline_methods()})
    for (Method m : *list)
      if (name == method_name(m)) return m;
  std::string valid;
  for (const std::vector<Method>* list : {&all_methods(), &baseline_methods()})
    for (Method m : *list) valid += std::string(valid.empty() ? "" : ", ") + method_name(m);
  fail(Status::InvalidArgument, "unknown shadow method '" + name + "' (valid: " + valid + ")");
}

std::vector<Method> parse_method_list(const std::string& list) {
  std::vector<Method> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ','))
    if (item == "all") out.insert(out.end(), all_methods().begin(), all_methods().end());
    else if (item == "baselines") out.insert(out.end(), baseline_methods().begin(), baseline_methods().end());
    else if (!item.empty()) out.push_back(parse_method(item));
  if (out.empty()) fail(Status::InvalidArgument, "empty method list");
  return out;
}

}  // namespace hs
