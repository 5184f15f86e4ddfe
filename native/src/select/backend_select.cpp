#include "select/backend_select.h"

#include <cstdio>
#include <mutex>
#include <set>
#include <utility>

#include "core/error.h"
#include "cpu/cpu_backend.h"
#if HS_HAVE_VULKAN
#include "vulkan/vulkan_factory.h"
#endif

namespace hs {
namespace {

// A device backend with the CPU behind it (see backend_select.h). Without a device (auto on a
// machine with no GPU) it is the CPU backend alone.
class FallbackBackend final : public Backend {
 public:
  // `cpu_for_unsupported`: methods the device does not build run on the CPU ("auto"); otherwise
  // the device's refusal is the caller's error ("vulkan").
  FallbackBackend(std::unique_ptr<Backend> device, NoticeSink notices, bool cpu_for_unsupported)
      : device_(std::move(device)), notices_(std::move(notices)), cpu_for_unsupported_(cpu_for_unsupported) {}

  const char* name() const override { return device_ ? device_->name() : cpu_.name(); }

  bool supports(Method method) const override {
    return !device_ || cpu_for_unsupported_ || device_->supports(method);
  }

  VisibilityMap build_visibility(const BuildRequest& request) override {
    if (device_ && cpu_for_unsupported_ && !device_->supports(request.method)) {
      notices_(std::string("backend \"auto\" builds '") + method_name(request.method) + "' on the CPU (the " +
               device_->name() + " backend does not)");
    } else if (device_) {
      try {
        return device_->build_visibility(request);
      } catch (const DeviceLostError& e) {
        device_lost(e);
      }
    }
    return cpu_.build_visibility(request);
  }

  void camera_view(const CameraFrame& frame, const std::atomic<bool>* cancel, CameraImages& out) override {
    if (device_) {
      const size_t timings = out.timings.size();
      try {
        device_->camera_view(frame, cancel, out);
        return;
      } catch (const DeviceLostError& e) {
        device_lost(e);
      } catch (const Error& e) {
        if (e.status() != Status::Unsupported) throw;
        notices_(std::string("the camera view runs on the CPU: ") + e.what());
      }
      out.timings.resize(timings);  // what the device measured before it gave up
    }
    cpu_.camera_view(frame, cancel, out);
  }

  void begin_frame() override {
    cpu_.begin_frame();  // the CPU keeps its light setups from frame to frame
    if (device_) device_->begin_frame();
  }
  void forget_kept() override {
    cpu_.forget_kept();
    if (device_) device_->forget_kept();
  }
  void end_frame() override {
    cpu_.end_frame();
    if (device_) device_->end_frame();  // a device lost mid-frame has nothing left to free
  }

 private:
  void device_lost(const DeviceLostError& e) {
    notices_(std::string(e.what()) + "; continuing on the CPU backend");
    device_.reset();
  }

  std::unique_ptr<Backend> device_;
  cpu::CpuBackend cpu_;
  NoticeSink notices_;
  bool cpu_for_unsupported_;
};

}  // namespace

NoticeSink stderr_notices() {
  return [](const std::string& message) {
    static std::mutex mutex;
    static std::set<std::string> said;
    const std::lock_guard<std::mutex> lock(mutex);
    if (said.insert(message).second) std::fprintf(stderr, "hairshadow: %s\n", message.c_str());
  };
}

std::unique_ptr<Backend> create_backend(const std::string& name, NoticeSink notices) {
  if (name != "cpu" && name != "vulkan" && name != "auto")
    fail(Status::InvalidArgument, "unknown backend '" + name + "' (valid: cpu, vulkan, auto)");
  if (!notices) notices = stderr_notices();
  std::unique_ptr<Backend> device;
#if HS_HAVE_VULKAN
  if (name == "vulkan") device = vk::create_vulkan_backend(false);
  if (name == "auto") {
    try {
      device = vk::create_vulkan_backend(true);
    } catch (const Error& e) {
      notices(std::string("backend \"auto\" uses the CPU: ") + e.what());
    }
  }
#else
  if (name == "vulkan")
    fail(Status::Unsupported, "the Vulkan backend is not built into this library; use \"cpu\" or \"auto\"");
#endif
  return with_cpu_fallback(std::move(device), std::move(notices), name == "auto");
}

std::unique_ptr<Backend> with_cpu_fallback(std::unique_ptr<Backend> device, NoticeSink notices,
                                           bool cpu_for_unsupported) {
  if (!notices) notices = stderr_notices();
  return std::make_unique<FallbackBackend>(std::move(device), std::move(notices), cpu_for_unsupported);
}

}  // namespace hs
