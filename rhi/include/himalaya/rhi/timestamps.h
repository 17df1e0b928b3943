#pragma once
// GPU timestamp queries (benchmarks): write N timestamps into a command buffer, read them back as
// milliseconds after the submission completed.
#include <himalaya/rhi/context.h>

#include <vector>

namespace himalaya::rhi {

class GpuTimer {
public:
    GpuTimer() = default;
    // kUnsupported when the queue cannot write timestamps.
    [[nodiscard]] static Result<GpuTimer> create(Context& ctx, uint32_t max_timestamps);
    ~GpuTimer() { reset(); }
    GpuTimer(GpuTimer&& o) noexcept { *this = std::move(o); }
    GpuTimer& operator=(GpuTimer&& o) noexcept;
    GpuTimer(const GpuTimer&) = delete;
    GpuTimer& operator=(const GpuTimer&) = delete;
    void reset();

    // Resets all queries; record before the first write() of a submission.
    void begin(VkCommandBuffer cmd) const;
    // Writes timestamp `index` once all previous work reached `stage`.
    void write(VkCommandBuffer cmd, uint32_t index,
               VkPipelineStageFlags2 stage = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT) const;
    // Raw tick values of timestamps 0..count-1 (blocks until available); ticks_to_ms converts.
    [[nodiscard]] Result<std::vector<uint64_t>> read(uint32_t count) const;
    [[nodiscard]] double ticks_to_ms(uint64_t ticks) const { return double(ticks) * period_ns_ * 1e-6; }

private:
    Context* ctx_ = nullptr;
    VkQueryPool pool_ = VK_NULL_HANDLE;
    uint32_t count_ = 0;
    double period_ns_ = 1.0;
    uint64_t valid_mask_ = ~0ull;
};

}  // namespace himalaya::rhi
