// One small owning class per Vulkan object kind, each created by a Device factory method
// (vulkan_device.h) and destroyed by its destructor: move-only, copy deleted. Every object holds
// a pointer to its Device, so it must not outlive it; the backend declares its Device before
// the objects it creates, so members are destroyed in the right order.
//
// A command buffer references buffers, pipelines and descriptor sets without owning them: keep
// them alive until CommandBuffer::submit_and_wait() has returned (the build does: it waits on
// every submission before its resources go out of scope).
#pragma once

#include "vulkan/vulkan_loader.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace hs::vk {

class Device;

// Wrapped Vulkan objects alive in this process: the context-lifetime test checks it returns to its
// starting value after contexts are destroyed.
int64_t live_objects();

// Counts itself in live_objects() for as long as it (or what it was moved into) exists.
class LiveObject {
 public:
  LiveObject();
  LiveObject(LiveObject&& other) noexcept;
  LiveObject& operator=(LiveObject&& other) noexcept;
  LiveObject(const LiveObject&) = delete;
  LiveObject& operator=(const LiveObject&) = delete;
  ~LiveObject();

 private:
  bool counted_ = true;
};

// A storage buffer with its own memory. Device-local buffers on discrete GPUs are not mapped;
// staging buffers and device-local memory that is also host-visible (integrated GPUs, lavapipe)
// are mapped for the buffer's lifetime.
class Buffer {
 public:
  Buffer(Buffer&& other) noexcept;
  Buffer& operator=(Buffer&& other) noexcept;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer();

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  void* mapped() const { return mapped_; }  // nullptr unless host-visible
  const std::string& name() const { return name_; }

 private:
  friend class Device;
  Buffer() = default;
  void release();
  const Device* device_ = nullptr;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  uint64_t allocation_ = 0;  // bytes counted in Device::allocated_bytes()
  void* mapped_ = nullptr;
  std::string name_;
  LiveObject live_;
};

// The descriptor set layout (storage buffers at bindings 0..n-1) and push-constant range shared
// by a family of compute pipelines.
class PipelineLayout {
 public:
  PipelineLayout(PipelineLayout&& other) noexcept;
  PipelineLayout& operator=(PipelineLayout&&) = delete;
  PipelineLayout(const PipelineLayout&) = delete;
  PipelineLayout& operator=(const PipelineLayout&) = delete;
  ~PipelineLayout();

  VkPipelineLayout handle() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }
  uint32_t binding_count() const { return binding_count_; }
  uint32_t push_constant_bytes() const { return push_constant_bytes_; }

 private:
  friend class Device;
  PipelineLayout() = default;
  const Device* device_ = nullptr;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  uint32_t binding_count_ = 0;
  uint32_t push_constant_bytes_ = 0;
  LiveObject live_;
};

// A compute pipeline and the shader module it was built from.
class ComputePipeline {
 public:
  ComputePipeline(ComputePipeline&& other) noexcept;
  ComputePipeline& operator=(ComputePipeline&&) = delete;
  ComputePipeline(const ComputePipeline&) = delete;
  ComputePipeline& operator=(const ComputePipeline&) = delete;
  ~ComputePipeline();

  VkPipeline handle() const { return pipeline_; }
  const PipelineLayout& layout() const { return *layout_; }
  const std::string& name() const { return name_; }

 private:
  friend class Device;
  ComputePipeline() = default;
  const Device* device_ = nullptr;
  const PipelineLayout* layout_ = nullptr;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
  std::string name_;
  LiveObject live_;
};

// One descriptor set with every binding of its layout written: in its own pool
// (Device::create_descriptor_set), or allocated from a DescriptorPool that frees it.
class DescriptorSet {
 public:
  DescriptorSet(DescriptorSet&& other) noexcept;
  DescriptorSet& operator=(DescriptorSet&&) = delete;
  DescriptorSet(const DescriptorSet&) = delete;
  DescriptorSet& operator=(const DescriptorSet&) = delete;
  ~DescriptorSet();

  VkDescriptorSet handle() const { return set_; }

 private:
  friend class Device;
  friend class DescriptorPool;
  DescriptorSet() = default;
  const Device* device_ = nullptr;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;  // owned; VK_NULL_HANDLE when a DescriptorPool's
  VkDescriptorSet set_ = VK_NULL_HANDLE;
  LiveObject live_;
};

// The descriptor sets of one build: allocated from pools of kSetsPerPool sets (another pool
// when one is full), all freed with it. Its sets must not outlive it.
class DescriptorPool {
 public:
  static constexpr uint32_t kSetsPerPool = 16;  // a light build makes up to 8, the camera view 9
  explicit DescriptorPool(const Device& device) : device_(&device) {}
  DescriptorPool(DescriptorPool&&) = delete;
  DescriptorPool(const DescriptorPool&) = delete;
  DescriptorPool& operator=(const DescriptorPool&) = delete;
  ~DescriptorPool();

  // `buffers[i]` is bound at binding i (one per binding of `layout`).
  DescriptorSet allocate(const class PipelineLayout& layout, const std::vector<const Buffer*>& buffers);

 private:
  const Device* device_;
  std::vector<VkDescriptorPool> pools_;
  std::vector<uint32_t> bindings_;  // storage-buffer descriptors each pool was sized for
  uint32_t used_ = kSetsPerPool;    // sets taken from pools_.back()
  LiveObject live_;
};

// Timestamps written by command buffers; read back in milliseconds.
class TimestampQueries {
 public:
  TimestampQueries(TimestampQueries&& other) noexcept;
  TimestampQueries& operator=(TimestampQueries&&) = delete;
  TimestampQueries(const TimestampQueries&) = delete;
  TimestampQueries& operator=(const TimestampQueries&) = delete;
  ~TimestampQueries();

  VkQueryPool handle() const { return pool_; }
  uint32_t count() const { return count_; }
  // Milliseconds between queries `from` and `to`, both written by completed submissions.
  double elapsed_ms(uint32_t from, uint32_t to) const;

 private:
  friend class Device;
  TimestampQueries() = default;
  const Device* device_ = nullptr;
  VkQueryPool pool_ = VK_NULL_HANDLE;
  uint32_t count_ = 0;
  LiveObject live_;
};

// A primary command buffer with the fence its submission signals. begin() ... end() records,
// submit_and_wait() runs it and blocks until the GPU is done (a lost device throws
// DeviceLostError, a GPU that does not finish within `timeout_s` too).
class CommandBuffer {
 public:
  CommandBuffer(CommandBuffer&& other) noexcept;
  CommandBuffer& operator=(CommandBuffer&&) = delete;
  CommandBuffer(const CommandBuffer&) = delete;
  CommandBuffer& operator=(const CommandBuffer&) = delete;
  ~CommandBuffer();

  VkCommandBuffer handle() const { return cmd_; }
  void begin();
  void end();
  void submit_and_wait(const std::string& what, double timeout_s = 600.0);

  // Recording helpers.
  void bind(const ComputePipeline& pipeline, const DescriptorSet& set);
  void push_constants(const PipelineLayout& layout, const void* data, uint32_t bytes);
  void dispatch(uint32_t x, uint32_t y, uint32_t z);
  void compute_barrier();  // shader writes visible to the next dispatch's reads and writes
  void copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset = 0,
            VkDeviceSize dst_offset = 0);
  void reset_queries(const TimestampQueries& q);
  void timestamp(const TimestampQueries& q, uint32_t index);

 private:
  friend class Device;
  CommandBuffer() = default;
  const Device* device_ = nullptr;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  LiveObject live_;
};

}  // namespace hs::vk
