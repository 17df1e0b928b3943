#pragma once
// The frame loop of a Renderer on the context's own queue, written once: FrameRing::begin (waits
// until the slot's previous submission finished) -> graph reset -> hooks.before -> the target
// import -> Renderer::record -> hooks.after -> compile -> execute -> vkQueueSubmit2 (hook waits,
// hook signals + the renderer's signals) -> Renderer::after_submit. Used by the CLI, the viewer,
// the benchmarks and the tests; a host with its own submits records Renderer::record into its own
// graph instead (docs/integration.md).
//
// Threading: render thread only.
#include <himalaya/renderer/renderer.h>

#include <functional>
#include <memory>
#include <optional>
#include <vector>

namespace himalaya::renderer {

// What a caller adds to one frame. Every member is optional.
struct FrameHooks {
    // Imports this frame's tonemapping target (swapchain or offscreen image); empty or nullopt:
    // no tonemapping this frame (accumulation and denoising only).
    std::function<std::optional<graph::ImageId>(graph::RenderGraph&)> target;
    std::function<void(graph::RenderGraph&)> before;  // passes before the renderer's
    std::function<void(graph::RenderGraph&, std::optional<graph::ImageId>)>
        after;                                   // passes after (e.g. UI on the target)
    std::vector<VkSemaphoreSubmitInfo> waits;    // e.g. the swapchain acquire semaphore
    std::vector<VkSemaphoreSubmitInfo> signals;  // e.g. the present semaphore
};

class FrameLoop {
public:
    [[nodiscard]] static Result<std::unique_ptr<FrameLoop>> create(rhi::Context& ctx);

    // Records and submits one frame of `renderer`; returns the Context timeline value of the
    // submission (Context::wait on it to read results back).
    [[nodiscard]] Result<uint64_t> run(Renderer& renderer, const FrameHooks& hooks = {});

    // Waits until the submission last made from the next slot has finished (run() does this itself;
    // callers that reuse per-slot objects before run(), e.g. a swapchain acquire semaphore, call it).
    [[nodiscard]] Status wait_for_next_slot() const;
    // The frame-in-flight slot the next run() records into.
    [[nodiscard]] uint32_t next_slot() const { return ring_.frame_index(); }
    [[nodiscard]] uint64_t frames() const { return ring_.frame_number(); }
    [[nodiscard]] graph::RenderGraph& graph() { return *graph_; }

private:
    FrameLoop() = default;
    rhi::Context* ctx_ = nullptr;
    rhi::FrameRing ring_;
    std::unique_ptr<graph::RenderGraph> graph_;
};

}  // namespace himalaya::renderer
