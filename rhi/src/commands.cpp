#include <himalaya/rhi/commands.h>

#include <utility>

namespace himalaya::rhi {

Result<TimelineSemaphore> TimelineSemaphore::create(Context& ctx, uint64_t initial, const char* name) {
    VkSemaphoreTypeCreateInfo type_info{VK_STRUCTURE_TYPE_SEMAPHORE_TYPE_CREATE_INFO};
    type_info.semaphoreType = VK_SEMAPHORE_TYPE_TIMELINE;
    type_info.initialValue = initial;
    VkSemaphoreCreateInfo info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO, &type_info};
    TimelineSemaphore s;
    s.ctx_ = &ctx;
    HIMALAYA_VK(vkCreateSemaphore(ctx.device(), &info, nullptr, &s.semaphore_));
    if (name) ctx.set_name(VK_OBJECT_TYPE_SEMAPHORE, uint64_t(s.semaphore_), name);
    return s;
}

TimelineSemaphore& TimelineSemaphore::operator=(TimelineSemaphore&& other) noexcept {
    if (this != &other) {
        reset();
        ctx_ = std::exchange(other.ctx_, nullptr);
        semaphore_ = std::exchange(other.semaphore_, VK_NULL_HANDLE);
    }
    return *this;
}

void TimelineSemaphore::reset() {
    if (semaphore_ && ctx_) {
        VkDevice device = ctx_->device();
        VkSemaphore s = semaphore_;
        ctx_->defer_destroy([device, s] { vkDestroySemaphore(device, s, nullptr); });
    }
    semaphore_ = VK_NULL_HANDLE;
}

uint64_t TimelineSemaphore::value() const {
    uint64_t v = 0;
    vkGetSemaphoreCounterValue(ctx_->device(), semaphore_, &v);
    return v;
}

VkResult TimelineSemaphore::wait(uint64_t value, uint64_t timeout_ns) const {
    VkSemaphoreWaitInfo info{VK_STRUCTURE_TYPE_SEMAPHORE_WAIT_INFO};
    info.semaphoreCount = 1;
    info.pSemaphores = &semaphore_;
    info.pValues = &value;
    return vkWaitSemaphores(ctx_->device(), &info, timeout_ns);
}

Status TimelineSemaphore::signal(uint64_t value) const {
    VkSemaphoreSignalInfo info{VK_STRUCTURE_TYPE_SEMAPHORE_SIGNAL_INFO};
    info.semaphore = semaphore_;
    info.value = value;
    HIMALAYA_VK(vkSignalSemaphore(ctx_->device(), &info));
    return {};
}

Status one_time_submit(Context& ctx, const std::function<void(VkCommandBuffer)>& record) {
    VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
    pool_info.queueFamilyIndex = ctx.queue_family();
    VkCommandPool pool = VK_NULL_HANDLE;
    HIMALAYA_VK(vkCreateCommandPool(ctx.device(), &pool_info, nullptr, &pool));
    struct PoolGuard {
        VkDevice device;
        VkCommandPool pool;
        ~PoolGuard() { vkDestroyCommandPool(device, pool, nullptr); }
    } guard{ctx.device(), pool};

    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    HIMALAYA_VK(vkAllocateCommandBuffers(ctx.device(), &alloc, &cmd));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    HIMALAYA_VK(vkBeginCommandBuffer(cmd, &begin));
    record(cmd);
    HIMALAYA_VK(vkEndCommandBuffer(cmd));
    VkCommandBufferSubmitInfo cmd_info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
    cmd_info.commandBuffer = cmd;
    auto value = ctx.submit({&cmd_info, 1});
    if (!value) return value.error();
    return ctx.wait(*value);
}

Result<FrameRing> FrameRing::create(Context& ctx) {
    FrameRing ring;
    ring.ctx_ = &ctx;
    for (uint32_t i = 0; i < ctx.frames_in_flight(); ++i) {
        VkCommandPoolCreateInfo pool_info{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
        pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
        pool_info.queueFamilyIndex = ctx.queue_family();
        HIMALAYA_VK(vkCreateCommandPool(ctx.device(), &pool_info, nullptr, &ring.pools_[i]));
        VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
        alloc.commandPool = ring.pools_[i];
        alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
        alloc.commandBufferCount = 1;
        HIMALAYA_VK(vkAllocateCommandBuffers(ctx.device(), &alloc, &ring.buffers_[i]));
    }
    return ring;
}

FrameRing& FrameRing::operator=(FrameRing&& other) noexcept {
    if (this != &other) {
        reset();
        ctx_ = std::exchange(other.ctx_, nullptr);
        pools_ = std::exchange(other.pools_, {});
        buffers_ = std::exchange(other.buffers_, {});
        values_ = std::exchange(other.values_, {});
        slot_ = std::exchange(other.slot_, 0);
        frame_number_ = std::exchange(other.frame_number_, 0);
        recording_ = std::exchange(other.recording_, false);
    }
    return *this;
}

void FrameRing::reset() {
    if (!ctx_) return;
    for (uint32_t i = 0; i < ctx_->frames_in_flight(); ++i) {
        if (pools_[i]) {
            VkDevice device = ctx_->device();
            VkCommandPool pool = pools_[i];
            ctx_->defer_destroy([device, pool] { vkDestroyCommandPool(device, pool, nullptr); });
        }
    }
    pools_ = {};
    buffers_ = {};
    ctx_ = nullptr;
}

Result<VkCommandBuffer> FrameRing::begin() {
    if (recording_) return make_error(ErrorCode::kInternal, "FrameRing::begin called twice without submit");
    if (values_[slot_] != 0) HIMALAYA_TRY(ctx_->wait(values_[slot_]));
    ctx_->collect();
    HIMALAYA_VK(vkResetCommandPool(ctx_->device(), pools_[slot_], 0));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    HIMALAYA_VK(vkBeginCommandBuffer(buffers_[slot_], &begin));
    recording_ = true;
    return buffers_[slot_];
}

Result<uint64_t> FrameRing::submit(std::span<const VkSemaphoreSubmitInfo> waits,
                                   std::span<const VkSemaphoreSubmitInfo> signals) {
    if (!recording_) return make_error(ErrorCode::kInternal, "FrameRing::submit without begin");
    recording_ = false;
    HIMALAYA_VK(vkEndCommandBuffer(buffers_[slot_]));
    VkCommandBufferSubmitInfo cmd_info{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
    cmd_info.commandBuffer = buffers_[slot_];
    auto value = ctx_->submit({&cmd_info, 1}, waits, signals);
    if (!value) return value.error();
    values_[slot_] = *value;
    slot_ = (slot_ + 1) % ctx_->frames_in_flight();
    ++frame_number_;
    return *value;
}

}  // namespace himalaya::rhi
