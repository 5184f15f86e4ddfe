// The Vulkan device: headless (no window system, no surface extensions), compute only, Vulkan
// 1.2+. It owns the instance and the loader it came from, and is the factory of every other
// Vulkan object (vulkan_resources.h). One Device per context; used by one thread at a time.
#pragma once

#include "vulkan/vulkan_loader.h"
#include "vulkan/vulkan_resources.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace hs::vk {

// Which physical devices a Device::create() may pick.
enum class DeviceChoice {
  GpuOnly,  // discrete, then integrated ("auto": a CPU implementation such as lavapipe is no gain)
  Any,      // discrete, integrated, virtual, then CPU implementations ("vulkan": lavapipe counts)
};

struct PhysicalDeviceInfo {
  VkPhysicalDevice handle = VK_NULL_HANDLE;
  std::string name;
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  uint32_t api_version = 0;
  uint32_t queue_family = 0;         // a compute-capable family
  bool timestamps = false;           // that family writes timestamps
  float timestamp_period_ns = 1.0f;  // nanoseconds per timestamp tick
  bool float64 = false;              // shaderFloat64 (the exact sort's double prefix sum)
  VkPhysicalDeviceLimits limits{};
  uint64_t device_local_bytes = 0;  // size of the largest device-local heap
  std::string unusable;             // empty if the backend can run on it, else why not

  std::string describe() const;  // "llvmpipe (LLVM 15.0.6, 256 bits) (cpu, Vulkan 1.3)"
};

const char* device_type_name(VkPhysicalDeviceType type);

enum class MemoryKind {
  DeviceLocal,  // where the passes read and write; mapped only if it is host-visible anyway
  Staging,      // host-visible and coherent: uploads and readbacks on discrete GPUs
};

class Device {
 public:
  // Opens the loader, creates an instance and a device on the best physical device `choice`
  // allows. Throws hs::Error(Unsupported) saying what is missing: the loader, a driver, or a
  // suitable device (listing the devices found and why each was refused).
  static std::unique_ptr<Device> create(DeviceChoice choice);
  // Every physical device the loader reports, usable or not (for messages and tests).
  static std::vector<PhysicalDeviceInfo> enumerate();

  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;
  ~Device();  // waits for the queue to go idle, then destroys the device and instance

  const PhysicalDeviceInfo& info() const { return info_; }
  const DeviceFunctions& fn() const { return fn_; }
  VkDevice handle() const { return device_; }
  VkQueue queue() const { return queue_; }

  // ---- factory ----------------------------------------------------------------------------
  // `name` says what the buffer holds; it appears in every error about it. Throws
  // hs::Error(OutOfMemory) naming the buffer when it exceeds the device's storage-buffer range
  // or the memory does not fit.
  Buffer create_buffer(const std::string& name, uint64_t bytes, MemoryKind kind) const;
  PipelineLayout create_pipeline_layout(uint32_t storage_buffers, uint32_t push_constant_bytes) const;
  ComputePipeline create_pipeline(const PipelineLayout& layout, const std::string& name,
                                  const uint32_t* spirv, size_t words) const;
  // `buffers[i]` is bound at binding i (one per binding of `layout`).
  DescriptorSet create_descriptor_set(const PipelineLayout& layout,
                                      const std::vector<const Buffer*>& buffers) const;
  CommandBuffer create_command_buffer() const;
  TimestampQueries create_timestamp_queries(uint32_t count) const;

  // Writes `buffers` into `set` (one per binding of `layout`).
  void write_descriptor_set(VkDescriptorSet set, const PipelineLayout& layout,
                            const std::vector<const Buffer*>& buffers) const;

  // ---- transfers (blocking) ---------------------------------------------------------------
  // Mapped buffers are copied on the host; others through one staging buffer and command buffer
  // the device keeps and reuses, in slices of at most kStagingBytes.
  static constexpr uint64_t kStagingBytes = uint64_t(64) << 20;
  void upload(const Buffer& dst, const void* data, uint64_t bytes, uint64_t dst_offset = 0) const;
  void download(const Buffer& src, void* data, uint64_t bytes) const;

  // Device memory currently allocated through this device, and its high-water mark.
  uint64_t allocated_bytes() const { return allocated_; }
  uint64_t peak_bytes() const { return peak_; }
  void reset_peak() const { peak_ = allocated_; }

 private:
  friend class Buffer;
  Device() = default;
  uint32_t memory_type(uint32_t type_bits, MemoryKind kind, bool& host_visible) const;
  // The staging buffer, at least `bytes` (up to kStagingBytes) large, and the transfer commands.
  const Buffer& staging(uint64_t bytes) const;
  void release_memory(uint64_t bytes) const { allocated_ -= bytes; }

  // Declared in destruction order (reverse): the loader outlives the instance, the instance
  // outlives the device.
  std::unique_ptr<Loader> loader_;
  VkInstance instance_ = VK_NULL_HANDLE;
  InstanceFunctions ifn_;
  PhysicalDeviceInfo info_;
  VkPhysicalDeviceMemoryProperties memory_{};
  VkDevice device_ = VK_NULL_HANDLE;
  DeviceFunctions fn_;
  VkQueue queue_ = VK_NULL_HANDLE;
  mutable uint64_t allocated_ = 0;
  mutable uint64_t peak_ = 0;
  mutable std::unique_ptr<Buffer> staging_;  // grown on demand, kept; destroyed before the device
  mutable std::unique_ptr<CommandBuffer> transfer_;
  LiveObject live_;
};

}  // namespace hs::vk
