#include "backend/build_request.h"

#include <string>

#include "core/error.h"
#include "core/params.h"

namespace hs {

void check_memory(uint64_t bytes, uint64_t limit, const char* what) {
  if (bytes > limit)
    fail_over_limit(std::string(what) + " needs " + std::to_string(bytes >> 20) +
                                  " MiB, over memory_limit_mb (" + std::to_string(limit >> 20) +
                                  " MiB); lower shadow_resolution");
}

void check_casters(const std::vector<const Strands*>& hair) {
  bool casts = false;
  size_t segments = 0;
  for (const Strands* s : hair) casts = casts || s->has_nonzero_segment(), segments += s->segment_count();
  if (segments > 0 && !casts)
    fail(Status::InvalidArgument, "the scene has no hair segments to cast shadows (every segment has zero length)");
}

PreparedRequest prepare_request(const BuildRequest& req) {
  PreparedRequest p;
  p.settings = req.settings;
  if (req.light.kernel_width > 0.0f) p.settings.kernel_width = req.light.kernel_width;  // per-light softness
  validate_settings(p.settings);
  p.resolution = req.light.shadow_resolution > 0 ? req.light.shadow_resolution : p.settings.shadow_resolution;
  if (p.resolution < kMinShadowResolution || p.resolution > kMaxShadowResolution)
    fail(Status::InvalidArgument, "light shadow_resolution " + std::to_string(p.resolution) + " is out of range [" +
                                      std::to_string(kMinShadowResolution) + ", " +
                                      std::to_string(kMaxShadowResolution) + "]");
  p.memory_limit = uint64_t(p.settings.memory_limit_mb) << 20;
  check_casters(req.hair);
  return p;
}

VisibilityMap start_map(const BuildRequest& req, const PreparedRequest& prepared, const char* backend) {
  VisibilityMap map;
  map.method = req.method;
  map.resolution = prepared.resolution;
  map.receiver_bias = prepared.settings.receiver_bias;
  map.stats.method = req.method;
  map.stats.backend = backend;
  return map;
}

LightView fit_light_view(const BuildRequest& req, int resolution) {
  std::vector<glm::vec3> casters;
  size_t n = 0;
  for (const Strands* s : req.hair) n += s->point_count();
  casters.reserve(n + req.fit_points.size());
  for (const Strands* s : req.hair) casters.insert(casters.end(), s->points.begin(), s->points.end());
  casters.insert(casters.end(), req.fit_points.begin(), req.fit_points.end());
  return LightView::fit(req.light, casters, resolution);
}

}  // namespace hs
