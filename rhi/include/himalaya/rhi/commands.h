#pragma once
// Command recording: per-frame-in-flight command pools (Context::frames_in_flight()), one-time submits, and
// a RAII timeline semaphore.
//
// Threading: a FrameRing and its command buffers belong to one thread (the render thread).
// TimelineSemaphore::wait/value may be called from any thread.
#include <himalaya/rhi/context.h>

#include <array>
#include <functional>

namespace himalaya::rhi {

class TimelineSemaphore {
public:
    TimelineSemaphore() = default;
    [[nodiscard]] static Result<TimelineSemaphore> create(Context& ctx, uint64_t initial = 0,
                                                          const char* name = nullptr);
    ~TimelineSemaphore() { reset(); }
    TimelineSemaphore(TimelineSemaphore&& other) noexcept { *this = std::move(other); }
    TimelineSemaphore& operator=(TimelineSemaphore&& other) noexcept;
    TimelineSemaphore(const TimelineSemaphore&) = delete;
    TimelineSemaphore& operator=(const TimelineSemaphore&) = delete;
    void reset();

    [[nodiscard]] VkSemaphore handle() const { return semaphore_; }
    [[nodiscard]] uint64_t value() const;
    // VK_SUCCESS when reached, VK_TIMEOUT when the timeout passed first, else an error code.
    [[nodiscard]] VkResult wait(uint64_t value, uint64_t timeout_ns) const;
    // Host-side signal (tests and CPU producers).
    [[nodiscard]] Status signal(uint64_t value) const;

private:
    Context* ctx_ = nullptr;
    VkSemaphore semaphore_ = VK_NULL_HANDLE;
};

// Records `record` into a fresh command buffer, submits it and waits for it to finish.
[[nodiscard]] Status one_time_submit(Context& ctx, const std::function<void(VkCommandBuffer)>& record);

// Command pools and buffers for Context::frames_in_flight() frames. begin() waits until the slot's previous
// submission finished, resets its pool and begins its command buffer; submit() ends and submits it.
class FrameRing {
public:
    FrameRing() = default;
    [[nodiscard]] static Result<FrameRing> create(Context& ctx);
    ~FrameRing() { reset(); }
    FrameRing(FrameRing&& other) noexcept { *this = std::move(other); }
    FrameRing& operator=(FrameRing&& other) noexcept;
    FrameRing(const FrameRing&) = delete;
    FrameRing& operator=(const FrameRing&) = delete;
    void reset();

    [[nodiscard]] Result<VkCommandBuffer> begin();
    [[nodiscard]] Result<uint64_t> submit(std::span<const VkSemaphoreSubmitInfo> waits = {},
                                          std::span<const VkSemaphoreSubmitInfo> signals = {});
    [[nodiscard]] uint32_t frame_index() const { return slot_; }
    [[nodiscard]] uint64_t frame_number() const { return frame_number_; }
    // Timeline value of the submission made from `slot` (0 = never submitted).
    [[nodiscard]] uint64_t slot_value(uint32_t slot) const { return values_[slot]; }

private:
    Context* ctx_ = nullptr;
    std::array<VkCommandPool, kMaxFramesInFlight> pools_{};
    std::array<VkCommandBuffer, kMaxFramesInFlight> buffers_{};
    std::array<uint64_t, kMaxFramesInFlight> values_{};
    uint32_t slot_ = 0;
    uint64_t frame_number_ = 0;
    bool recording_ = false;
};

}  // namespace himalaya::rhi
