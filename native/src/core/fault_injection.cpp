#include "core/fault_injection.h"

#include <atomic>
#include <mutex>

#include "core/error.h"

namespace hs::fault {
namespace {
std::atomic<bool> g_armed{false};
std::mutex g_mutex;
std::string g_pass;  // guarded by g_mutex
bool g_fired = false;
}  // namespace

void arm(const std::string& pass) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_pass = pass, g_fired = false;
  g_armed.store(true, std::memory_order_release);
}

void disarm() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_armed.store(false, std::memory_order_release);
}

bool fired() {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_fired;
}

void point(const std::string& pass) {
  if (!g_armed.load(std::memory_order_relaxed)) return;
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    if (!g_armed.load(std::memory_order_relaxed) || pass != g_pass) return;
    g_armed.store(false, std::memory_order_relaxed);  // once: the tile tasks still running pass on
    g_fired = true;
  }
  fail(Status::OutOfMemory, "injected fault in the '" + pass + "' pass (test hook)");
}

}  // namespace hs::fault
