// Runs the passes of one build over a segment raster: geometry passes over its tiles (one task
// per tile, so per-texel sums keep one order) and per-texel steps over the map, each timed into
// the build stats under its name. The light views and the camera view share it.
#pragma once

#include <atomic>
#include <numeric>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>

#include "core/error.h"
#include "core/timing.h"
#include "cpu/segment_raster.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

class PassRunner {
 public:
  const SegmentRaster& raster() const { return raster_; }
  PassRunner(const SegmentRaster& raster, const std::atomic<bool>* cancel, BuildStats& stats)
      : raster_(raster), cancel_(cancel), stats_(stats) {}

  template <class Visit>
  void geometry(const char* name, Visit visit) {
    const auto t0 = Clock::now();
    const uint32_t n_tiles = raster_.tile_count();
    const bool count = stats_.geometry_passes == 0;  // count fragments once, in the first pass
    std::vector<uint64_t> per_tile(count ? n_tiles : 0, 0);
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, n_tiles, 1), [&](const tbb::blocked_range<uint32_t>& r) {
      for (uint32_t t = r.begin(); t != r.end(); ++t) {
        if (cancelled()) return;
        if (count) {
          uint64_t n = 0;
          raster_.rasterize_tile(t, [&](const Fragment& f) { ++n, visit(f); });
          per_tile[t] = n;
        } else {
          raster_.rasterize_tile(t, visit);
        }
      }
    });
    throw_if_cancelled();
    if (count) stats_.fragments = std::accumulate(per_tile.begin(), per_tile.end(), uint64_t(0));
    stats_.passes.push_back({name, ms_since(t0), true});
    ++stats_.geometry_passes;
  }

  template <class F>
  void per_texel(const char* name, F f) {
    const auto t0 = Clock::now();
    const size_t n = size_t(raster_.width()) * size_t(raster_.height());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& r) {
      if (cancelled()) return;
      for (size_t i = r.begin(); i != r.end(); ++i) f(i);
    });
    throw_if_cancelled();
    stats_.passes.push_back({name, ms_since(t0), false});
  }

 private:
  bool cancelled() const { return cancel_ && cancel_->load(std::memory_order_relaxed); }
  void throw_if_cancelled() const {
    if (cancelled()) fail(Status::Cancelled, "visibility build cancelled");
  }
  const SegmentRaster& raster_;
  const std::atomic<bool>* cancel_;
  BuildStats& stats_;
};

}  // namespace hs::cpu
