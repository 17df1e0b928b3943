#pragma once
// Vulkan context: instance, physical-device selection, device and queue, VMA allocator, pipeline
// cache, submission timeline and deferred destruction. Either owns everything (create) or wraps a
// host application's handles without taking ownership (wrap).
//
// Threading: create/wrap/destroy on one thread. submit(), defer_destroy() and collect() are
// internally synchronized and may be called from any thread; everything else is read-only after
// creation. The validation message counter is atomic.
#include <himalaya/rhi/vk_result.h>

#include <vk_mem_alloc.h>
#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

namespace himalaya::rhi {

// Optional capabilities. In DeviceInfo from enumerate_devices(): what the device supports. In
// Context::info(): what is enabled on the context's device, which is what every module decides on
// (Context::create enables what it uses; Context::wrap takes what the host enabled, never guesses).
struct DeviceFeatures {
    bool descriptor_indexing = false;  // runtime arrays + partially bound + update-after-bind
    // Supported: VK_NV_cooperative_matrix. Enabled: VK_NV_cooperative_matrix with its
    // cooperativeMatrix feature, vulkanMemoryModel and shaderFloat16 (what the GPU UNet's fast path
    // needs; Context::create enables them where the device has them).
    bool cooperative_matrix = false;
    // The same for VK_KHR_cooperative_matrix (supported: the extension; enabled: with its
    // cooperativeMatrix feature, vulkanMemoryModel and shaderFloat16): the fast path's KHR build.
    bool cooperative_matrix_khr = false;
    bool shader_float16 = false;
    bool storage_16bit = false;
    bool timestamps = false;  // timestampComputeAndGraphics
    bool ray_query = false;   // VK_KHR_ray_query (not used yet)
    bool swapchain = false;   // VK_KHR_swapchain
};

// Most frames in flight a context supports (ContextOptions / ExternalHandles::frames_in_flight).
inline constexpr uint32_t kMaxFramesInFlight = 8;

struct DeviceInfo {
    uint32_t index = 0;
    std::string name;
    VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
    uint32_t api_version = 0;
    std::string driver;
    DeviceFeatures features;
    float timestamp_period_ns = 1.0f;
    uint64_t device_local_bytes = 0;
    uint32_t subgroup_size = 0;             // VkPhysicalDeviceVulkan11Properties::subgroupSize
    uint32_t max_compute_shared_bytes = 0;  // maxComputeSharedMemorySize
};

// Human-readable device type ("discrete GPU", "CPU", ...).
const char* device_type_name(VkPhysicalDeviceType type);

// Test seam: faults the context injects at fixed points, so tests reach failure paths on purpose.
// All off by default; hosts leave them so (the cost when off is one compare per submit()).
struct ContextFaults {
    // Not 0: the submit() that would signal timeline value N (the N-th successful submission of the
    // context) and every later one return VK_ERROR_DEVICE_LOST (kDeviceLost) without submitting, as
    // a vkQueueSubmit2 that lost the device does. Nothing is signalled, so whatever waits on that
    // submission's signals (e.g. the Denoiser's readback) waits for a value that never comes.
    uint64_t device_lost_at_submit = 0;
};

struct ContextOptions {
    std::string app_name = "himalaya";
    // Khronos validation + synchronization validation + debug messenger. Default: the
    // HIMALAYA_VALIDATION environment variable ("1" enables).
    bool validation = false;
    bool validation_from_env = true;
    // Device: index or name substring; empty = HIMALAYA_DEVICE env, else prefer a discrete GPU.
    std::string device;
    // Extra instance extensions (e.g. GLFW's surface extensions) and whether a swapchain is needed.
    std::vector<std::string> instance_extensions;
    bool require_swapchain = false;
    // Frames the CPU may record ahead of the GPU (1..kMaxFramesInFlight): the size of every
    // per-frame ring (command pools, uniform buffers, descriptor sets).
    uint32_t frames_in_flight = 2;
    ContextFaults faults;  // test seam, see ContextFaults
};

// Handles owned by a host application; wrap() never destroys them. The device must be Vulkan 1.3
// with dynamicRendering, synchronization2 and timelineSemaphore enabled.
struct ExternalHandles {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;  // graphics + compute + transfer capable
    uint32_t queue_family = 0;
    VmaAllocator allocator = VK_NULL_HANDLE;  // optional: created (and owned) by us when null
    // What the host ENABLED on `device` (features and extensions), not what the device supports:
    // e.g. descriptor_indexing only if the host enabled descriptorIndexing, runtimeDescriptorArray,
    // descriptorBindingPartiallyBound, shaderSampledImageArrayNonUniformIndexing and
    // descriptorBindingSampledImageUpdateAfterBind. `timestamps` is a device limit and is read
    // from the device whatever is given here.
    DeviceFeatures enabled;
    uint32_t frames_in_flight = 2;  // 1..kMaxFramesInFlight
};

// A point on the two timelines work can be submitted on: the context's own (Context::submit) and
// the host's (Context::begin_host_submission). Reached when both values have completed.
struct SubmissionPoint {
    uint64_t own = 0;
    uint64_t host = 0;
};

// Lists the Vulkan devices visible to the loader with their features.
[[nodiscard]] Result<std::vector<DeviceInfo>> enumerate_devices(const ContextOptions& options = {});

class Context {
public:
    [[nodiscard]] static Result<std::unique_ptr<Context>> create(const ContextOptions& options = {});
    [[nodiscard]] static Result<std::unique_ptr<Context>> wrap(const ExternalHandles& handles);
    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    [[nodiscard]] VkInstance instance() const { return instance_; }
    [[nodiscard]] VkPhysicalDevice physical_device() const { return physical_device_; }
    [[nodiscard]] VkDevice device() const { return device_; }
    [[nodiscard]] VkQueue queue() const { return queue_; }
    [[nodiscard]] uint32_t queue_family() const { return queue_family_; }
    [[nodiscard]] VmaAllocator allocator() const { return allocator_; }
    [[nodiscard]] VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
    [[nodiscard]] const DeviceInfo& info() const { return info_; }
    [[nodiscard]] bool validation_enabled() const { return validation_; }
    [[nodiscard]] bool owns_device() const { return owns_device_; }
    [[nodiscard]] uint32_t frames_in_flight() const { return frames_in_flight_; }

    // Validation messages (warnings and errors) seen so far; tests require zero.
    [[nodiscard]] uint32_t validation_message_count() const { return validation_messages_.load(); }
    [[nodiscard]] std::string last_validation_message() const;

    // Submits to the queue (vkQueueSubmit2) and signals the context's submission timeline; returns
    // the timeline value that completes with this submission. Extra waits/signals are appended.
    [[nodiscard]] Result<uint64_t> submit(std::span<const VkCommandBufferSubmitInfo> command_buffers,
                                          std::span<const VkSemaphoreSubmitInfo> waits = {},
                                          std::span<const VkSemaphoreSubmitInfo> signals = {});
    // Blocks until the submission timeline reaches `value` (timeout in ns).
    [[nodiscard]] Status wait(uint64_t value, uint64_t timeout_ns = UINT64_MAX) const;
    [[nodiscard]] uint64_t completed_value() const;
    [[nodiscard]] uint64_t last_submitted_value() const { return submitted_.load(); }
    [[nodiscard]] Status wait_idle();

    // Host-driven frames (wrapped contexts whose host submits its own command buffers). Before
    // recording a frame, the host says which value its submission of that frame will signal on
    // its own timeline (values increase; the first is >= 1). From then on every deferred
    // destruction and staging reuse also waits for the host timeline to reach the value of the
    // frame in which it was requested. The host either gives us its timeline semaphore (we read
    // its counter) or reports completed values itself (host_completed), e.g. after a fence wait.
    void begin_host_submission(uint64_t value);
    void set_host_timeline(VkSemaphore timeline);
    void host_completed(uint64_t value);
    [[nodiscard]] uint64_t host_completed_value() const;

    // The point after which everything recorded so far (own submits made, the frame being
    // recorded) has finished: own = the next own submission when frames are submitted through
    // submit(), else the last one; host = the host frame being recorded (0 without host frames).
    [[nodiscard]] SubmissionPoint recording_point() const;
    // The point of the frame just submitted (after submit() or the host's vkQueueSubmit2).
    [[nodiscard]] SubmissionPoint submitted_point() const;
    [[nodiscard]] bool reached(const SubmissionPoint& point) const;

    // Runs `destroy` once recording_point() at the time of the call has been reached (never while
    // the GPU may use the object, including a command buffer still being recorded). collect()
    // runs what is due; the destructor runs everything after waiting idle.
    void defer_destroy(std::function<void()> destroy);
    void collect();

    // Debug names for handles (no-op without VK_EXT_debug_utils).
    void set_name(VkObjectType type, uint64_t handle, const char* name) const;
    void begin_label(VkCommandBuffer cmd, const char* name, const float color[4]) const;
    void end_label(VkCommandBuffer cmd) const;

    struct Impl;

private:
    Context() = default;
    [[nodiscard]] Status init_common();

    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    uint32_t queue_family_ = 0;
    VmaAllocator allocator_ = VK_NULL_HANDLE;
    VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
    VkSemaphore timeline_ = VK_NULL_HANDLE;
    DeviceInfo info_;
    bool validation_ = false;
    bool debug_utils_ = false;
    bool owns_instance_ = false;
    bool owns_device_ = false;
    bool owns_allocator_ = false;

    std::atomic<uint32_t> validation_messages_{0};
    mutable std::mutex message_mutex_;
    std::string last_message_;

    std::mutex submit_mutex_;
    std::atomic<uint64_t> submitted_{0};
    std::mutex deferred_mutex_;
    std::vector<std::pair<SubmissionPoint, std::function<void()>>> deferred_;
    uint32_t frames_in_flight_ = 2;
    ContextFaults faults_;
    std::atomic<uint64_t> host_pending_{0};   // value of the host frame being recorded / last submitted
    std::atomic<uint64_t> host_reported_{0};  // host_completed()
    std::atomic<VkSemaphore> host_timeline_{VK_NULL_HANDLE};

    PFN_vkSetDebugUtilsObjectNameEXT set_name_fn_ = nullptr;
    PFN_vkCmdBeginDebugUtilsLabelEXT begin_label_fn_ = nullptr;
    PFN_vkCmdEndDebugUtilsLabelEXT end_label_fn_ = nullptr;

    friend VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                         VkDebugUtilsMessageTypeFlagsEXT,
                                                         const VkDebugUtilsMessengerCallbackDataEXT*, void*);
};

}  // namespace himalaya::rhi
