#include <himalaya/rhi/timestamps.h>

#include <utility>

namespace himalaya::rhi {

Result<GpuTimer> GpuTimer::create(Context& ctx, uint32_t max_timestamps) {
    if (!ctx.info().features.timestamps) {
        return make_error(ErrorCode::kUnsupported, "device '" + ctx.info().name + "' cannot write timestamps");
    }
    uint32_t family_count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(ctx.physical_device(), &family_count, nullptr);
    std::vector<VkQueueFamilyProperties> families(family_count);
    vkGetPhysicalDeviceQueueFamilyProperties(ctx.physical_device(), &family_count, families.data());
    const uint32_t bits = families[ctx.queue_family()].timestampValidBits;
    if (bits == 0) return make_error(ErrorCode::kUnsupported, "queue family has no timestamp support");
    GpuTimer t;
    t.ctx_ = &ctx;
    t.count_ = max_timestamps;
    t.period_ns_ = ctx.info().timestamp_period_ns;
    t.valid_mask_ = bits >= 64 ? ~0ull : ((1ull << bits) - 1);
    VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    info.queryCount = max_timestamps;
    HIMALAYA_VK(vkCreateQueryPool(ctx.device(), &info, nullptr, &t.pool_));
    return t;
}

GpuTimer& GpuTimer::operator=(GpuTimer&& o) noexcept {
    if (this != &o) {
        reset();
        ctx_ = std::exchange(o.ctx_, nullptr);
        pool_ = std::exchange(o.pool_, VK_NULL_HANDLE);
        count_ = o.count_;
        period_ns_ = o.period_ns_;
        valid_mask_ = o.valid_mask_;
    }
    return *this;
}

void GpuTimer::reset() {
    if (pool_ && ctx_) {
        VkDevice device = ctx_->device();
        VkQueryPool pool = pool_;
        ctx_->defer_destroy([device, pool] { vkDestroyQueryPool(device, pool, nullptr); });
    }
    pool_ = VK_NULL_HANDLE;
}

void GpuTimer::begin(VkCommandBuffer cmd) const {
    vkCmdResetQueryPool(cmd, pool_, 0, count_);
}

void GpuTimer::write(VkCommandBuffer cmd, uint32_t index, VkPipelineStageFlags2 stage) const {
    vkCmdWriteTimestamp2(cmd, stage, pool_, index);
}

Result<std::vector<uint64_t>> GpuTimer::read(uint32_t count) const {
    std::vector<uint64_t> values(count);
    HIMALAYA_VK(vkGetQueryPoolResults(ctx_->device(), pool_, 0, count, count * sizeof(uint64_t), values.data(),
                                      sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    for (auto& v : values) v &= valid_mask_;
    return values;
}

}  // namespace himalaya::rhi
