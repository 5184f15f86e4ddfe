// Wall-clock timing of passes and stages, shared by every layer that reports milliseconds.
#pragma once

#include <chrono>

namespace hs {

using Clock = std::chrono::steady_clock;
inline double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace hs
