// Runs a build as one task per tile: the task rasterizes the tile's segments once into its thread's
// TileFragments, then runs every pass of the method as a sweep over them, with the per-texel state
// in tile-local arrays, and writes its own texels of the map. A tile whose fragments do not fit
// the buffer re-rasterizes for each sweep instead; the fragments and their order are the same, so
// is every map. One task owns a tile, so per-texel sums keep one order for any thread count.
//
// Stage times are core time summed over the tasks; the tile phase's wall time is then divided
// among the stages in proportion (PassTiming::ms), so the stages still add up to the build.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <tbb/enumerable_thread_specific.h>

#include "core/fault_injection.h"
#include "core/timing.h"
#include "cpu/segment_raster.h"
#include "cpu/tile_fragments.h"
#include "cpu/tile_sweeps.h"
#include "shadow/visibility_map.h"

namespace hs::cpu {

constexpr int kTileTexels = kTileSize * kTileSize;
static_assert(kTileTexels <= 256, "TexelRuns' slot <-> texel maps are bytes");

// One thread's reusable storage: the fragment buffer and the tile-local per-texel arrays.
struct TileThreadScratch {
  TileFragments narrow, wide;      // the light views' and the camera view's forms
  TileFragments by_texel;          // the same fragments grouped by texel (stable: order kept)
  uint32_t texel_begin[kTileSize * kTileSize + 1] = {};
  std::vector<float> texel_state;  // per-texel sums of the tile's passes
  // The same fragments interleaved for the vectorized sweeps (TexelRuns, cpu/tile_sweeps.h).
  std::vector<float> lane_depth, lane_b;
  uint32_t lane_row[kTileSize * kTileSize + 1] = {};
  // Interleaved by count: the slots' offsets (counts in slot order) and slot <-> texel.
  uint32_t slot_begin[kTileSize * kTileSize + 1] = {};
  uint8_t slot_texel[kTileSize * kTileSize] = {}, texel_slot[kTileSize * kTileSize] = {};
};

// Owned by a backend so buffers live from build to build (no fresh pages on the hot path).
class TileScratch {
 public:
  // Fragments per tile one thread keeps before it falls back to re-rasterizing (10 MiB narrow).
  static constexpr size_t kMaxFragments = size_t(1) << 20;
  static constexpr size_t kFirstFragments = size_t(1) << 16;
  // A smaller `max_fragments` forces dense tiles onto the re-rasterizing path (the tests use it).
  explicit TileScratch(size_t max_fragments = kMaxFragments) : max_fragments_(max_fragments) {}
  size_t max_fragments() const { return max_fragments_; }
  TileThreadScratch& local() { return per_thread_.local(); }
  // Bytes held by every thread's buffers now.
  uint64_t memory_bytes() const;

 private:
  size_t max_fragments_;
  tbb::enumerable_thread_specific<TileThreadScratch> per_thread_;
};

// A fragment as a sweep sees it. `local` is the texel within the tile (y * 16 + x).
struct TileFragment {
  uint32_t local;
  float depth, b;
  bool core;
  // Wide (camera view) only.
  float a, t;
  uint32_t segment;
};

// One texel's fragments, in rasterize_tile's order: the arrays of TileFragments from `begin`.
struct TexelFragments {
  uint32_t n = 0;
  const float* depth = nullptr;
  const float* b = nullptr;
  const uint16_t* texel = nullptr;  // TileFragments::kCoreBit marks the core
  const float* a = nullptr;         // wide only
  const float* t = nullptr;
  const uint32_t* segment = nullptr;
};

// Core nanoseconds per stage, added by every tile task.
class StageTimes {
 public:
  static constexpr int kMaxStages = 16;
  explicit StageTimes(std::vector<std::string> names);
  int count() const { return int(names_.size()); }
  const std::string& name(int stage) const { return names_[size_t(stage)]; }
  void add(int stage, int64_t ns) { ns_[size_t(stage)].fetch_add(ns, std::memory_order_relaxed); }
  // Appends the stages as passes, dividing wall_ms among them by their share of core time.
  // `geometry[i]` marks the stages that are the method's geometry passes.
  void report(double wall_ms, const std::vector<bool>& geometry, BuildStats& stats) const;

 private:
  std::vector<std::string> names_;
  std::array<std::atomic<int64_t>, kMaxStages> ns_{};
};

// One task's view of a tile, or of a band of it: the texels [x0, x1) x [y0, y1) and their
// fragments, rasterized once. A tile too dense for the buffer is handed to the work in bands
// (rows, then single texels), each rasterized on its own; a texel's fragments are the same
// either way.
class TileContext {
 public:
  TileContext(const SegmentRaster& raster, uint32_t tile, TileThreadScratch& scratch, const TileFragments& fragments,
              int bx0, int by0, int bx1, int by1, StageTimes& times, Clock::time_point lap)
      : x0(bx0), y0(by0), x1(bx1), y1(by1), raster_(raster), scratch_(scratch), fragments_(fragments),
        times_(times), tile_(tile), lap_(lap) {
    tx0_ = int(tile % uint32_t(raster.tiles_x())) * kTileSize;
    ty0_ = int(tile / uint32_t(raster.tiles_x())) * kTileSize;
  }
  int x0, y0, x1, y1;  // the texels of this tile (or band) [x0, x1) x [y0, y1)

  uint32_t tile() const { return tile_; }
  const SegmentRaster& raster() const { return raster_; }
  size_t global(uint32_t local) const {
    return size_t(ty0_ + int(local / kTileSize)) * size_t(raster_.width()) + size_t(tx0_ + int(local % kTileSize));
  }
  // Calls f(local, global) for the texels in row order; `local` is the texel within the tile.
  template <class F>
  void texels(F f) const {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x)
        f(uint32_t((y - ty0_) * kTileSize + (x - tx0_)), size_t(y) * size_t(raster_.width()) + size_t(x));
  }
  // Calls f(local, global, n) for each row of those texels: n texels, consecutive both in the tile
  // and in the map, from `local` and `global` (one copy a row where a copy a texel was slow).
  template <class F>
  void texel_rows(F f) const {
    for (int y = y0; y < y1; ++y)
      f(uint32_t((y - ty0_) * kTileSize + (x0 - tx0_)), size_t(y) * size_t(raster_.width()) + size_t(x0),
        size_t(x1 - x0));
  }
  // The thread's per-texel scratch, at least `floats` long (contents undefined).
  float* texel_state(size_t floats) {
    if (scratch_.texel_state.size() < floats) scratch_.texel_state.resize(floats);
    return scratch_.texel_state.data();
  }
  size_t fragment_count() const { return fragments_.count; }
  // The fragments in rasterize_tile's order, for sweeps that read the arrays themselves.
  const TileFragments& fragments() const { return fragments_; }

  // Calls visit(const TileFragment&) for every fragment, in rasterize_tile's order.
  template <class Visit>
  void sweep(Visit&& visit) const {
    const TileFragments& F = fragments_;
    TileFragment f{};
    const bool wide = F.wide();
    for (size_t i = 0; i < F.count; ++i) {
      const uint16_t tx = F.texel[i];
      f.local = tx & TileFragments::kTexelMask;
      f.core = (tx & TileFragments::kCoreBit) != 0;
      f.depth = F.depth[i];
      f.b = F.b[i];
      if (wide) f.a = F.a[i], f.t = F.t[i], f.segment = F.segment[i];
      visit(f);
    }
  }
  // Calls f(local, global, const TexelFragments&) for the texels in row order, each with its own
  // fragments in their order (grouped once per tile by a stable counting sort).
  template <class F>
  void by_texel(F f) {
    if (!grouped_) group();
    const TileFragments& G = scratch_.by_texel;
    texels([&](uint32_t l, size_t g) {
      const uint32_t begin = scratch_.texel_begin[l];
      TexelFragments s;
      s.n = scratch_.texel_begin[l + 1] - begin;
      s.depth = G.depth + begin;
      s.b = G.b + begin;
      s.texel = G.texel + begin;
      if (G.wide()) s.a = G.a + begin, s.t = G.t + begin, s.segment = G.segment + begin;
      f(l, g, s);
    });
  }
  // The tile's fragments by texel for the vectorized sweeps (cpu/tile_sweeps.h): interleaved,
  // or grouped where the camera view's resolve groups them anyway (wide) or where interleaving
  // would pad too much. by_count: interleaved with the texels in lanes by fragment count
  // (TexelRuns::texel_of), for a caller that keeps its per-texel state in that slot order.
  TexelRuns runs(bool by_count = false) {
    if (!fragments_.wide() && ((!interleaved_ && !grouped_) || (interleaved_ && by_count_ != by_count)))
      interleave(by_count);
    if (interleaved_) {
      TexelRuns r{by_count_ ? scratch_.slot_begin : scratch_.texel_begin, scratch_.lane_depth.data(),
                  scratch_.lane_b.data()};
      r.lanes = lanes_;
      r.row = scratch_.lane_row;
      if (by_count_) r.texel_of = scratch_.slot_texel, r.slot_of = scratch_.texel_slot;
      return r;
    }
    if (!grouped_) group();
    return {scratch_.texel_begin, scratch_.by_texel.depth, scratch_.by_texel.b};
  }
  // Ends the current stage: its time since the last lap goes to `stage`.
  void lap(int stage) {
    fault::point(times_.name(stage));  // a test may fail this pass (core/fault_injection.h)
    const auto now = Clock::now();
    times_.add(stage, std::chrono::duration_cast<std::chrono::nanoseconds>(now - lap_).count());
    lap_ = now;
  }

 private:
  void group();
  void interleave(bool by_count);
  // Each texel's fragment count into scratch_.texel_begin (as offsets).
  void count_texels();
  const SegmentRaster& raster_;
  TileThreadScratch& scratch_;
  const TileFragments& fragments_;
  StageTimes& times_;
  uint32_t tile_;
  int tx0_, ty0_;
  bool grouped_ = false;
  bool interleaved_ = false;
  bool by_count_ = false;  // the interleaved layout's lanes by fragment count
  int lanes_ = 0;
  Clock::time_point lap_;
};

// A tile's work after rasterizing: run by each tile task, with the tile's fragments.
class TileWork {
 public:
  virtual ~TileWork() = default;
  virtual void run(TileContext& tile) = 0;
};

struct TilePhaseResult {
  uint64_t fragments = 0;        // fragments of all tiles (one rasterization)
  uint64_t kept_tiles = 0;       // tiles whose fragments fit the buffer whole
  uint64_t fallback_tiles = 0;   // tiles handed over in bands, each rasterized on its own
  size_t largest_tile = 0;       // most fragments in one tile kept whole
};

// Runs `work` on every tile of `raster` (empty tiles included: they still write their texels),
// rasterizing each once first (a too dense tile: each band once). Stage `raster_stage` of `times` gets the rasterizer's time.
// Throws Status::Cancelled when `cancel` is set.
TilePhaseResult run_tiles(const SegmentRaster& raster, TileScratch& scratch, bool wide, uint64_t buffer_budget,
                          const std::atomic<bool>* cancel, StageTimes& times, int raster_stage, TileWork& work);

}  // namespace hs::cpu
