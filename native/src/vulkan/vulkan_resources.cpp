#include "vulkan/vulkan_resources.h"

#include <algorithm>
#include <atomic>
#include <chrono>

#include "vulkan/vulkan_check.h"
#include "vulkan/vulkan_device.h"

namespace hs::vk {
namespace {
std::atomic<int64_t> g_live_objects{0};
}  // namespace

int64_t live_objects() { return g_live_objects.load(); }

LiveObject::LiveObject() { g_live_objects.fetch_add(1); }
LiveObject::LiveObject(LiveObject&& other) noexcept : counted_(std::exchange(other.counted_, false)) {}
LiveObject& LiveObject::operator=(LiveObject&& other) noexcept {
  if (this != &other) {
    if (counted_) g_live_objects.fetch_sub(1);
    counted_ = std::exchange(other.counted_, false);
  }
  return *this;
}
LiveObject::~LiveObject() {
  if (counted_) g_live_objects.fetch_sub(1);
}

// ---- Buffer -------------------------------------------------------------------------------------
Buffer::Buffer(Buffer&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      buffer_(std::exchange(o.buffer_, VK_NULL_HANDLE)),
      memory_(std::exchange(o.memory_, VK_NULL_HANDLE)),
      size_(std::exchange(o.size_, 0)),
      allocation_(std::exchange(o.allocation_, 0)),
      mapped_(std::exchange(o.mapped_, nullptr)),
      name_(std::move(o.name_)),
      live_(std::move(o.live_)) {}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    release();
    device_ = std::exchange(o.device_, nullptr);
    buffer_ = std::exchange(o.buffer_, VK_NULL_HANDLE);
    memory_ = std::exchange(o.memory_, VK_NULL_HANDLE);
    size_ = std::exchange(o.size_, 0);
    allocation_ = std::exchange(o.allocation_, 0);
    mapped_ = std::exchange(o.mapped_, nullptr);
    name_ = std::move(o.name_);
    live_ = std::move(o.live_);
  }
  return *this;
}

void Buffer::release() {
  if (!device_) return;
  const DeviceFunctions& fn = device_->fn();
  if (buffer_) fn.vkDestroyBuffer(device_->handle(), buffer_, nullptr);
  if (memory_) fn.vkFreeMemory(device_->handle(), memory_, nullptr);  // also unmaps
  device_->release_memory(allocation_);
  buffer_ = VK_NULL_HANDLE, memory_ = VK_NULL_HANDLE, mapped_ = nullptr, allocation_ = 0, device_ = nullptr;
}

Buffer::~Buffer() { release(); }

// ---- PipelineLayout -----------------------------------------------------------------------------
PipelineLayout::PipelineLayout(PipelineLayout&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      set_layout_(std::exchange(o.set_layout_, VK_NULL_HANDLE)),
      layout_(std::exchange(o.layout_, VK_NULL_HANDLE)),
      binding_count_(o.binding_count_),
      push_constant_bytes_(o.push_constant_bytes_),
      live_(std::move(o.live_)) {}

PipelineLayout::~PipelineLayout() {
  if (!device_) return;
  if (layout_) device_->fn().vkDestroyPipelineLayout(device_->handle(), layout_, nullptr);
  if (set_layout_) device_->fn().vkDestroyDescriptorSetLayout(device_->handle(), set_layout_, nullptr);
}

// ---- ComputePipeline ----------------------------------------------------------------------------
ComputePipeline::ComputePipeline(ComputePipeline&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      layout_(o.layout_),
      module_(std::exchange(o.module_, VK_NULL_HANDLE)),
      pipeline_(std::exchange(o.pipeline_, VK_NULL_HANDLE)),
      name_(std::move(o.name_)),
      live_(std::move(o.live_)) {}

ComputePipeline::~ComputePipeline() {
  if (!device_) return;
  if (pipeline_) device_->fn().vkDestroyPipeline(device_->handle(), pipeline_, nullptr);
  if (module_) device_->fn().vkDestroyShaderModule(device_->handle(), module_, nullptr);
}

// ---- DescriptorSet ------------------------------------------------------------------------------
DescriptorSet::DescriptorSet(DescriptorSet&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      pool_(std::exchange(o.pool_, VK_NULL_HANDLE)),
      set_(std::exchange(o.set_, VK_NULL_HANDLE)),
      live_(std::move(o.live_)) {}

DescriptorSet::~DescriptorSet() {
  if (device_ && pool_)
    device_->fn().vkDestroyDescriptorPool(device_->handle(), pool_, nullptr);  // frees the set
}

// ---- DescriptorPool -----------------------------------------------------------------------------
DescriptorPool::~DescriptorPool() {
  for (VkDescriptorPool p : pools_) device_->fn().vkDestroyDescriptorPool(device_->handle(), p, nullptr);
}

DescriptorSet DescriptorPool::allocate(const PipelineLayout& layout, const std::vector<const Buffer*>& buffers) {
  if (used_ == kSetsPerPool || bindings_.back() < layout.binding_count()) {
    // Sized for the widest layout (the camera view's) so one pool serves both.
    const uint32_t bindings = std::max<uint32_t>(layout.binding_count(), bindings_.empty() ? 0 : bindings_.back());
    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, bindings * kSetsPerPool};
    VkDescriptorPoolCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    info.maxSets = kSetsPerPool;
    info.poolSizeCount = 1;
    info.pPoolSizes = &size;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    HS_VK_CHECK(device_->fn().vkCreateDescriptorPool(device_->handle(), &info, nullptr, &pool));
    pools_.push_back(pool);
    bindings_.push_back(bindings);
    used_ = 0;
  }
  DescriptorSet s;
  s.device_ = device_;
  VkDescriptorSetLayout set_layout = layout.set_layout();
  VkDescriptorSetAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  alloc.descriptorPool = pools_.back();
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &set_layout;
  HS_VK_CHECK(device_->fn().vkAllocateDescriptorSets(device_->handle(), &alloc, &s.set_));
  ++used_;
  device_->write_descriptor_set(s.set_, layout, buffers);
  return s;
}

// ---- TimestampQueries ---------------------------------------------------------------------------
TimestampQueries::TimestampQueries(TimestampQueries&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      pool_(std::exchange(o.pool_, VK_NULL_HANDLE)),
      count_(o.count_),
      live_(std::move(o.live_)) {}

TimestampQueries::~TimestampQueries() {
  if (device_ && pool_) device_->fn().vkDestroyQueryPool(device_->handle(), pool_, nullptr);
}

double TimestampQueries::elapsed_ms(uint32_t from, uint32_t to) const {
  uint64_t t[2] = {0, 0};
  HS_VK_CHECK(device_->fn().vkGetQueryPoolResults(device_->handle(), pool_, from, 1, sizeof(uint64_t), &t[0],
                                                  sizeof(uint64_t),
                                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  HS_VK_CHECK(device_->fn().vkGetQueryPoolResults(device_->handle(), pool_, to, 1, sizeof(uint64_t), &t[1],
                                                  sizeof(uint64_t),
                                                  VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  const double ticks = t[1] >= t[0] ? double(t[1] - t[0]) : 0.0;
  return ticks * double(device_->info().timestamp_period_ns) * 1e-6;
}

// ---- CommandBuffer ------------------------------------------------------------------------------
CommandBuffer::CommandBuffer(CommandBuffer&& o) noexcept
    : device_(std::exchange(o.device_, nullptr)),
      pool_(std::exchange(o.pool_, VK_NULL_HANDLE)),
      cmd_(std::exchange(o.cmd_, VK_NULL_HANDLE)),
      fence_(std::exchange(o.fence_, VK_NULL_HANDLE)),
      live_(std::move(o.live_)) {}

CommandBuffer::~CommandBuffer() {
  if (!device_) return;
  if (fence_) device_->fn().vkDestroyFence(device_->handle(), fence_, nullptr);
  if (pool_) device_->fn().vkDestroyCommandPool(device_->handle(), pool_, nullptr);  // frees cmd_
}

void CommandBuffer::begin() {
  HS_VK_CHECK(device_->fn().vkResetCommandBuffer(cmd_, 0));
  VkCommandBufferBeginInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  info.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  HS_VK_CHECK(device_->fn().vkBeginCommandBuffer(cmd_, &info));
}

void CommandBuffer::end() { HS_VK_CHECK(device_->fn().vkEndCommandBuffer(cmd_)); }

void CommandBuffer::submit_and_wait(const std::string& what, double timeout_s) {
  const DeviceFunctions& fn = device_->fn();
  HS_VK_CHECK(fn.vkResetFences(device_->handle(), 1, &fence_));
  VkSubmitInfo submit{};
  submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &cmd_;
  if (fault_injected("device-lost"))
    throw DeviceLostError(
        "Vulkan: vkQueueSubmit failed with VK_ERROR_DEVICE_LOST (injected by HS_VULKAN_FAULT) during " +
        what);
  HS_VK_CHECK(fn.vkQueueSubmit(device_->queue(), 1, &submit, fence_));
  // Wait in one-second slices so a hung GPU turns into an error instead of blocking forever.
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const VkResult r = fn.vkWaitForFences(device_->handle(), 1, &fence_, VK_TRUE, 1000000000ull);
    if (r == VK_SUCCESS) return;
    if (r != VK_TIMEOUT) HS_VK_CHECK(r);
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      // The work may still reference our resources: wait for the device before anything is freed.
      fn.vkDeviceWaitIdle(device_->handle());
      throw DeviceLostError("Vulkan: " + what + " did not finish within " + std::to_string(int(timeout_s)) +
                            " s");
    }
  }
}

void CommandBuffer::bind(const ComputePipeline& pipeline, const DescriptorSet& set) {
  const VkDescriptorSet s = set.handle();
  device_->fn().vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
  device_->fn().vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout().handle(), 0,
                                        1, &s, 0, nullptr);
}

void CommandBuffer::push_constants(const PipelineLayout& layout, const void* data, uint32_t bytes) {
  device_->fn().vkCmdPushConstants(cmd_, layout.handle(), VK_SHADER_STAGE_COMPUTE_BIT, 0, bytes, data);
}

void CommandBuffer::dispatch(uint32_t x, uint32_t y, uint32_t z) {
  device_->fn().vkCmdDispatch(cmd_, x, y, z);
}

void CommandBuffer::compute_barrier() {
  VkMemoryBarrier barrier{};
  barrier.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
  barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  barrier.dstAccessMask =
      VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT;
  device_->fn().vkCmdPipelineBarrier(cmd_,
                                     VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                                     VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                                     1, &barrier, 0, nullptr, 0, nullptr);
}

void CommandBuffer::copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset,
                         VkDeviceSize dst_offset) {
  VkBufferCopy region{src_offset, dst_offset, bytes};
  device_->fn().vkCmdCopyBuffer(cmd_, src.handle(), dst.handle(), 1, &region);
}

void CommandBuffer::reset_queries(const TimestampQueries& q) {
  device_->fn().vkCmdResetQueryPool(cmd_, q.handle(), 0, q.count());
}

void CommandBuffer::timestamp(const TimestampQueries& q, uint32_t index) {
  device_->fn().vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, q.handle(), index);
}

}  // namespace hs::vk
