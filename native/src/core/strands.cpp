#include "core/strands.h"

#include <cmath>

#include "core/error.h"

namespace hs {

size_t Strands::segment_count() const {
  size_t n = 0;
  for (size_t s = 0; s + 1 < offsets.size(); ++s) {
    const uint32_t len = offsets[s + 1] - offsets[s];
    n += len > 1 ? len - 1 : 0;
  }
  return n;
}

bool Strands::has_nonzero_segment() const {
  for (size_t s = 0; s + 1 < offsets.size(); ++s)
    for (uint32_t i = offsets[s]; i + 1 < offsets[s + 1]; ++i)
      if (points[i] != points[i + 1]) return true;
  return false;
}

void validate(const Strands& strands, const std::string& what) {
  const std::string prefix = what.empty() ? std::string() : what + ": ";
  if (strands.offsets.empty() || strands.offsets.front() != 0)
    fail(Status::InvalidArgument, prefix + "strand offsets must start at 0");
  if (strands.offsets.back() != strands.points.size())
    fail(Status::InvalidArgument, prefix + "last strand offset (" + std::to_string(strands.offsets.back()) +
                                      ") does not equal the point count (" + std::to_string(strands.points.size()) + ")");
  for (size_t s = 0; s + 1 < strands.offsets.size(); ++s)
    if (strands.offsets[s + 1] < strands.offsets[s])
      fail(Status::InvalidArgument, prefix + "strand offsets decrease at strand " + std::to_string(s));
  const size_t n = strands.points.size();
  if (strands.radius.size() != n || strands.opacity.size() != n)
    fail(Status::InvalidArgument, prefix + "radius and opacity must have one value per point");
  if (!strands.color.empty() && strands.color.size() != n)
    fail(Status::InvalidArgument, prefix + "colour must be empty or have one value per point");
  for (size_t i = 0; i < n; ++i) {
    const glm::vec3& p = strands.points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      fail(Status::InvalidArgument, prefix + "point " + std::to_string(i) + " has a non-finite coordinate");
    if (!std::isfinite(strands.radius[i]) || strands.radius[i] < 0.0f)
      fail(Status::InvalidArgument, prefix + "point " + std::to_string(i) + " has a negative or non-finite radius");
    if (!(strands.opacity[i] >= 0.0f && strands.opacity[i] <= 1.0f))
      fail(Status::InvalidArgument, prefix + "point " + std::to_string(i) + " has an opacity outside [0, 1]");
  }
}

std::vector<uint32_t> segment_first_points(const std::vector<const Strands*>& hair) {
  std::vector<uint32_t> out;
  size_t base = 0;
  for (const Strands* s : hair) {
    for (size_t k = 0; k + 1 < s->offsets.size(); ++k)
      for (uint32_t i = s->offsets[k]; i + 1 < s->offsets[k + 1]; ++i) out.push_back(uint32_t(base + i));
    base += s->point_count();
  }
  return out;
}

}  // namespace hs
