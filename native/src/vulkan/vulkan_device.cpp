#include "vulkan/vulkan_device.h"

#include <algorithm>
#include <cstring>
#include <sstream>

#include "raster_shared.h"
#include "vulkan/vulkan_check.h"

namespace hs::vk {
namespace {

constexpr uint32_t kRequiredApi = VK_API_VERSION_1_2;

std::string version_string(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v));
}

std::string mib(uint64_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

// An instance with no extensions and no layers: headless compute needs neither.
VkInstance create_instance(const Loader& loader) {
  const GlobalFunctions& g = loader.functions();
  uint32_t loader_version = VK_API_VERSION_1_0;
  if (g.vkEnumerateInstanceVersion) g.vkEnumerateInstanceVersion(&loader_version);
  if (loader_version < kRequiredApi)
    fail(Status::Unsupported, "the Vulkan loader " + loader.path() + " supports Vulkan " +
                                  version_string(loader_version) + "; the backend needs 1.2");
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "hairshadow";
  app.pEngineName = "hairshadow";
  app.apiVersion = kRequiredApi;
  VkInstanceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  info.pApplicationInfo = &app;
  VkInstance instance = VK_NULL_HANDLE;
  const VkResult r = g.vkCreateInstance(&info, nullptr, &instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    fail(Status::Unsupported,
         "Vulkan: no driver is installed (vkCreateInstance: VK_ERROR_INCOMPATIBLE_DRIVER)");
  HS_VK_CHECK(r);
  return instance;
}

PhysicalDeviceInfo describe_physical_device(const InstanceFunctions& fn, VkPhysicalDevice pd) {
  PhysicalDeviceInfo d;
  d.handle = pd;
  VkPhysicalDeviceProperties props;
  fn.vkGetPhysicalDeviceProperties(pd, &props);
  d.name = props.deviceName;
  d.type = props.deviceType;
  d.api_version = props.apiVersion;
  d.limits = props.limits;
  d.timestamp_period_ns = props.limits.timestampPeriod;
  VkPhysicalDeviceFeatures features;
  fn.vkGetPhysicalDeviceFeatures(pd, &features);
  d.float64 = features.shaderFloat64 == VK_TRUE;
  VkPhysicalDeviceMemoryProperties mem;
  fn.vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h)
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.device_local_bytes = std::max<uint64_t>(d.device_local_bytes, mem.memoryHeaps[h].size);

  uint32_t n_families = 0;
  fn.vkGetPhysicalDeviceQueueFamilyProperties(pd, &n_families, nullptr);
  std::vector<VkQueueFamilyProperties> families(n_families);
  fn.vkGetPhysicalDeviceQueueFamilyProperties(pd, &n_families, families.data());
  // Prefer a compute-only family (async compute on discrete GPUs), else any with compute.
  int chosen = -1;
  for (uint32_t f = 0; f < n_families; ++f) {
    if (!(families[f].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    const bool compute_only = !(families[f].queueFlags & VK_QUEUE_GRAPHICS_BIT);
    if (chosen < 0 || (compute_only && (families[size_t(chosen)].queueFlags & VK_QUEUE_GRAPHICS_BIT)))
      chosen = int(f);
  }
  const VkPhysicalDeviceLimits& l = props.limits;
  const uint32_t shared_bytes = HS_SEGMENT_BATCH * 84 + 16;  // tile_raster.glsl: StagedSegment[] + a counter
  if (d.api_version < kRequiredApi)
    d.unusable = "supports Vulkan " + version_string(d.api_version) + ", needs 1.2";
  else if (chosen < 0)
    d.unusable = "has no compute queue";
  else if (l.maxPerStageDescriptorStorageBuffers < HS_BINDING_COUNT ||
           l.maxDescriptorSetStorageBuffers < HS_BINDING_COUNT)
    d.unusable = "allows " + std::to_string(l.maxPerStageDescriptorStorageBuffers) +
                 " storage buffers per stage, needs " + std::to_string(HS_BINDING_COUNT);
  else if (l.maxPushConstantsSize < sizeof(gpu::PassParams))
    d.unusable = "has too little push-constant space";
  else if (l.maxComputeSharedMemorySize < shared_bytes)
    d.unusable = "has too little compute shared memory";
  else if (l.maxComputeWorkGroupInvocations < HS_TILE_SIZE * HS_TILE_SIZE ||
           l.maxComputeWorkGroupSize[0] < HS_TILE_SIZE || l.maxComputeWorkGroupSize[1] < HS_TILE_SIZE)
    d.unusable = "does not allow 16x16 workgroups";
  if (chosen >= 0) {
    d.queue_family = uint32_t(chosen);
    d.timestamps = families[size_t(chosen)].timestampValidBits > 0 && d.timestamp_period_ns > 0.0f;
  }
  return d;
}

std::vector<PhysicalDeviceInfo> list_devices(const InstanceFunctions& fn, VkInstance instance) {
  uint32_t n = 0;
  HS_VK_CHECK(fn.vkEnumeratePhysicalDevices(instance, &n, nullptr));
  std::vector<VkPhysicalDevice> handles(n);
  if (n) {
    const VkResult r = fn.vkEnumeratePhysicalDevices(instance, &n, handles.data());
    if (r != VK_INCOMPLETE) HS_VK_CHECK(r);
    handles.resize(n);
  }
  std::vector<PhysicalDeviceInfo> out;
  for (VkPhysicalDevice pd : handles) out.push_back(describe_physical_device(fn, pd));
  return out;
}

int preference_rank(VkPhysicalDeviceType type, DeviceChoice choice) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return choice == DeviceChoice::Any ? 2 : -1;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return choice == DeviceChoice::Any ? 3 : -1;
    default: return choice == DeviceChoice::Any ? 4 : -1;
  }
}

}  // namespace

const char* device_type_name(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

std::string PhysicalDeviceInfo::describe() const {
  return name + " (" + device_type_name(type) + ", Vulkan " + version_string(api_version) + ")";
}

std::vector<PhysicalDeviceInfo> Device::enumerate() {
  Loader loader = Loader::open();
  const VkInstance instance = create_instance(loader);
  const InstanceFunctions fn = load_instance_functions(loader.functions(), instance);
  std::vector<PhysicalDeviceInfo> out;
  try {
    out = list_devices(fn, instance);
  } catch (...) {
    fn.vkDestroyInstance(instance, nullptr);
    throw;
  }
  fn.vkDestroyInstance(instance, nullptr);
  return out;
}

std::unique_ptr<Device> Device::create(DeviceChoice choice) {
  std::unique_ptr<Device> d(new Device());
  d->loader_ = std::make_unique<Loader>(Loader::open());
  d->instance_ = create_instance(*d->loader_);
  d->ifn_ = load_instance_functions(d->loader_->functions(), d->instance_);

  const std::vector<PhysicalDeviceInfo> devices = list_devices(d->ifn_, d->instance_);
  const PhysicalDeviceInfo* best = nullptr;
  int best_rank = 1 << 30;
  std::ostringstream found;
  for (const PhysicalDeviceInfo& pd : devices) {
    const int rank = preference_rank(pd.type, choice);
    found << (found.tellp() > 0 ? "; " : "") << pd.describe();
    if (!pd.unusable.empty())
      found << ": " << pd.unusable;
    else if (rank < 0)
      found << ": not a GPU";
    if (rank < 0 || !pd.unusable.empty()) continue;
    if (rank < best_rank) best = &pd, best_rank = rank;
  }
  if (!best)
    fail(Status::Unsupported,
         std::string("Vulkan: no ") +
             (choice == DeviceChoice::GpuOnly ? "discrete or integrated GPU" : "device") +
             " can run the backend (found: " + (devices.empty() ? "no devices" : found.str()) + ")");
  d->info_ = *best;
  d->ifn_.vkGetPhysicalDeviceMemoryProperties(d->info_.handle, &d->memory_);

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue{};
  queue.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  queue.queueFamilyIndex = d->info_.queue_family;
  queue.queueCount = 1;
  queue.pQueuePriorities = &priority;
  VkPhysicalDeviceFeatures features{};
  features.shaderFloat64 = d->info_.float64 ? VK_TRUE : VK_FALSE;
  VkDeviceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue;
  info.pEnabledFeatures = &features;
  HS_VK_CHECK(d->ifn_.vkCreateDevice(d->info_.handle, &info, nullptr, &d->device_));
  d->fn_ = load_device_functions(d->ifn_, d->device_);
  d->fn_.vkGetDeviceQueue(d->device_, d->info_.queue_family, 0, &d->queue_);
  return d;
}

Device::~Device() {
  transfer_.reset();
  staging_.reset();
  if (device_) {
    fn_.vkDeviceWaitIdle(device_);  // a lost device returns an error here; teardown goes on regardless
    fn_.vkDestroyDevice(device_, nullptr);
  }
  if (instance_) ifn_.vkDestroyInstance(instance_, nullptr);
}

uint32_t Device::memory_type(uint32_t type_bits, MemoryKind kind, bool& host_visible) const {
  const auto find = [&](VkMemoryPropertyFlags want, VkMemoryPropertyFlags avoid) -> int {
    for (uint32_t i = 0; i < memory_.memoryTypeCount; ++i) {
      const VkMemoryPropertyFlags f = memory_.memoryTypes[i].propertyFlags;
      if ((type_bits & (1u << i)) && (f & want) == want && (f & avoid) == 0) return int(i);
    }
    return -1;
  };
  const VkMemoryPropertyFlags host =
      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  int t = -1;
  if (kind == MemoryKind::DeviceLocal) {
    // Plain device-local memory first: on discrete GPUs the host-visible device-local type is the
    // small BAR window, which large buffers would exhaust. Unified memory (integrated GPUs,
    // lavapipe) has only host-visible device-local types: take one coherent and map it.
    t = find(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT);
    if (t < 0) t = find(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | host, 0);
    if (t < 0) t = find(VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
    if (t < 0) t = find(0, 0);
  } else {
    t = find(host | VK_MEMORY_PROPERTY_HOST_CACHED_BIT, 0);  // cached: fast readback
    if (t < 0) t = find(host, 0);
  }
  if (t < 0) fail(Status::Unsupported, "Vulkan: the device has no suitable memory type for a buffer");
  host_visible = (memory_.memoryTypes[t].propertyFlags & host) == host;
  return uint32_t(t);
}

Buffer Device::create_buffer(const std::string& name, uint64_t bytes, MemoryKind kind) const {
  const uint64_t size = std::max<uint64_t>(bytes, 16);  // Vulkan has no empty buffers
  if (kind == MemoryKind::DeviceLocal && size > info_.limits.maxStorageBufferRange)
    fail(Status::OutOfMemory,
         "Vulkan: " + name + " needs " + mib(size) + ", over the largest storage buffer " + info_.name +
             " allows (maxStorageBufferRange " + mib(info_.limits.maxStorageBufferRange) +
             "); lower shadow_resolution or use the cpu backend");
  Buffer b;
  b.device_ = this;
  b.size_ = size;
  b.name_ = name;
  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = size;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
               VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  HS_VK_CHECK(fn_.vkCreateBuffer(device_, &info, nullptr, &b.buffer_));
  VkMemoryRequirements req;
  fn_.vkGetBufferMemoryRequirements(device_, b.buffer_, &req);
  bool host_visible = false;
  VkMemoryAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = memory_type(req.memoryTypeBits, kind, host_visible);
  VkResult r = kind == MemoryKind::DeviceLocal && fault_injected("out-of-device-memory", name)
                   ? VK_ERROR_OUT_OF_DEVICE_MEMORY
                   : fn_.vkAllocateMemory(device_, &alloc, nullptr, &b.memory_);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
    fail(Status::OutOfMemory, "Vulkan: out of " +
                                  std::string(r == VK_ERROR_OUT_OF_HOST_MEMORY ? "host" : "device") +
                                  " memory allocating " + name + " (" + mib(size) + "; " + mib(allocated_) +
                                  " already allocated, device-local heap " + mib(info_.device_local_bytes) +
                                  " on " + info_.name + "); lower shadow_resolution or use the cpu backend");
  HS_VK_CHECK(r);
  allocated_ += req.size;
  peak_ = std::max(peak_, allocated_);
  b.allocation_ = req.size;  // given back by the destructor
  HS_VK_CHECK(fn_.vkBindBufferMemory(device_, b.buffer_, b.memory_, 0));
  if (kind == MemoryKind::DeviceLocal && fault_injected("unmapped-device-memory")) host_visible = false;
  if (host_visible) HS_VK_CHECK(fn_.vkMapMemory(device_, b.memory_, 0, VK_WHOLE_SIZE, 0, &b.mapped_));
  return b;
}

PipelineLayout Device::create_pipeline_layout(uint32_t storage_buffers, uint32_t push_constant_bytes) const {
  PipelineLayout l;
  l.device_ = this;
  l.binding_count_ = storage_buffers;
  l.push_constant_bytes_ = push_constant_bytes;
  std::vector<VkDescriptorSetLayoutBinding> bindings(storage_buffers);
  for (uint32_t i = 0; i < storage_buffers; ++i) {
    bindings[i] = {};
    bindings[i].binding = i;
    bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    bindings[i].descriptorCount = 1;
    bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
  }
  VkDescriptorSetLayoutCreateInfo set_info{};
  set_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
  set_info.bindingCount = storage_buffers;
  set_info.pBindings = bindings.data();
  HS_VK_CHECK(fn_.vkCreateDescriptorSetLayout(device_, &set_info, nullptr, &l.set_layout_));
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, push_constant_bytes};
  VkPipelineLayoutCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
  info.setLayoutCount = 1;
  info.pSetLayouts = &l.set_layout_;
  info.pushConstantRangeCount = push_constant_bytes ? 1 : 0;
  info.pPushConstantRanges = &range;
  HS_VK_CHECK(fn_.vkCreatePipelineLayout(device_, &info, nullptr, &l.layout_));
  return l;
}

ComputePipeline Device::create_pipeline(const PipelineLayout& layout, const std::string& name,
                                        const uint32_t* spirv, size_t words) const {
  ComputePipeline p;
  p.device_ = this;
  p.layout_ = &layout;
  p.name_ = name;
  VkShaderModuleCreateInfo module{};
  module.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
  module.codeSize = words * sizeof(uint32_t);
  module.pCode = spirv;
  HS_VK_CHECK(fn_.vkCreateShaderModule(device_, &module, nullptr, &p.module_));
  VkComputePipelineCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
  info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = p.module_;
  info.stage.pName = "main";
  info.layout = layout.handle();
  HS_VK_CHECK(fn_.vkCreateComputePipelines(device_, VK_NULL_HANDLE, 1, &info, nullptr, &p.pipeline_));
  return p;
}

DescriptorSet Device::create_descriptor_set(const PipelineLayout& layout,
                                            const std::vector<const Buffer*>& buffers) const {
  DescriptorSet s;
  s.device_ = this;
  VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, layout.binding_count()};
  VkDescriptorPoolCreateInfo pool{};
  pool.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
  pool.maxSets = 1;
  pool.poolSizeCount = 1;
  pool.pPoolSizes = &size;
  HS_VK_CHECK(fn_.vkCreateDescriptorPool(device_, &pool, nullptr, &s.pool_));
  VkDescriptorSetLayout set_layout = layout.set_layout();
  VkDescriptorSetAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  alloc.descriptorPool = s.pool_;
  alloc.descriptorSetCount = 1;
  alloc.pSetLayouts = &set_layout;
  HS_VK_CHECK(fn_.vkAllocateDescriptorSets(device_, &alloc, &s.set_));
  write_descriptor_set(s.set_, layout, buffers);
  return s;
}

void Device::write_descriptor_set(VkDescriptorSet set, const PipelineLayout& layout,
                                  const std::vector<const Buffer*>& buffers) const {
  if (buffers.size() != layout.binding_count())
    fail(Status::Internal, "Vulkan: a descriptor set needs one buffer per binding");
  std::vector<VkDescriptorBufferInfo> infos(buffers.size());
  std::vector<VkWriteDescriptorSet> writes(buffers.size());
  for (size_t i = 0; i < buffers.size(); ++i) {
    infos[i] = {buffers[i]->handle(), 0, VK_WHOLE_SIZE};
    writes[i] = {};
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = set;
    writes[i].dstBinding = uint32_t(i);
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
  }
  fn_.vkUpdateDescriptorSets(device_, uint32_t(writes.size()), writes.data(), 0, nullptr);
}

CommandBuffer Device::create_command_buffer() const {
  CommandBuffer c;
  c.device_ = this;
  VkCommandPoolCreateInfo pool{};
  pool.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pool.queueFamilyIndex = info_.queue_family;
  HS_VK_CHECK(fn_.vkCreateCommandPool(device_, &pool, nullptr, &c.pool_));
  VkCommandBufferAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  alloc.commandPool = c.pool_;
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  HS_VK_CHECK(fn_.vkAllocateCommandBuffers(device_, &alloc, &c.cmd_));
  VkFenceCreateInfo fence{};
  fence.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  HS_VK_CHECK(fn_.vkCreateFence(device_, &fence, nullptr, &c.fence_));
  return c;
}

TimestampQueries Device::create_timestamp_queries(uint32_t count) const {
  TimestampQueries q;
  q.device_ = this;
  q.count_ = count;
  VkQueryPoolCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = count;
  HS_VK_CHECK(fn_.vkCreateQueryPool(device_, &info, nullptr, &q.pool_));
  return q;
}

const Buffer& Device::staging(uint64_t bytes) const {
  const uint64_t want = std::min(bytes, kStagingBytes);
  if (!staging_ || staging_->size() < want) {
    staging_.reset();  // freed before the larger one is allocated
    staging_ = std::make_unique<Buffer>(create_buffer("staging buffer", want, MemoryKind::Staging));
  }
  if (!transfer_) transfer_ = std::make_unique<CommandBuffer>(create_command_buffer());
  return *staging_;
}

void Device::upload(const Buffer& dst, const void* data, uint64_t bytes, uint64_t dst_offset) const {
  if (bytes == 0) return;
  if (dst_offset + bytes > dst.size()) fail(Status::Internal, "Vulkan: upload larger than " + dst.name());
  if (dst.mapped()) {
    std::memcpy(static_cast<char*>(dst.mapped()) + dst_offset, data, bytes);
    return;
  }
  const Buffer& stage = staging(bytes);
  for (uint64_t done = 0; done < bytes; done += stage.size()) {
    const uint64_t n = std::min<uint64_t>(stage.size(), bytes - done);
    std::memcpy(stage.mapped(), static_cast<const char*>(data) + done, n);
    transfer_->begin();
    transfer_->copy(stage, dst, n, 0, dst_offset + done);
    transfer_->end();
    transfer_->submit_and_wait("upload of " + dst.name());
  }
}

void Device::download(const Buffer& src, void* data, uint64_t bytes) const {
  if (bytes == 0) return;
  if (bytes > src.size()) fail(Status::Internal, "Vulkan: download larger than " + src.name());
  if (src.mapped()) {
    std::memcpy(data, src.mapped(), bytes);
    return;
  }
  const Buffer& stage = staging(bytes);
  for (uint64_t done = 0; done < bytes; done += stage.size()) {
    const uint64_t n = std::min<uint64_t>(stage.size(), bytes - done);
    transfer_->begin();
    transfer_->copy(src, stage, n, done, 0);
    transfer_->end();
    transfer_->submit_and_wait("readback of " + src.name());
    std::memcpy(static_cast<char*>(data) + done, stage.mapped(), n);
  }
}

}  // namespace hs::vk
