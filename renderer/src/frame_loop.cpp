#include <himalaya/renderer/frame_loop.h>

namespace himalaya::renderer {

Result<std::unique_ptr<FrameLoop>> FrameLoop::create(rhi::Context& ctx) {
    std::unique_ptr<FrameLoop> loop(new FrameLoop());
    auto ring = rhi::FrameRing::create(ctx);
    if (!ring) return ring.error();
    loop->ctx_ = &ctx;
    loop->ring_ = std::move(*ring);
    loop->graph_ = std::make_unique<graph::RenderGraph>(&ctx);
    return loop;
}

Status FrameLoop::wait_for_next_slot() const {
    const uint64_t value = ring_.slot_value(ring_.frame_index());
    return value == 0 ? Status{} : ctx_->wait(value);
}

Result<uint64_t> FrameLoop::run(Renderer& renderer, const FrameHooks& hooks) {
    const uint32_t slot = ring_.frame_index();
    auto cmd = ring_.begin();
    if (!cmd) return cmd.error();
    graph_->reset();
    if (hooks.before) hooks.before(*graph_);
    std::optional<graph::ImageId> target;
    if (hooks.target) target = hooks.target(*graph_);
    auto info = renderer.record(*graph_, slot, target);
    if (!info) return info.error();
    if (hooks.after) hooks.after(*graph_, target);
    HIMALAYA_TRY(graph_->compile());
    graph_->execute(*cmd);
    std::vector<VkSemaphoreSubmitInfo> signals = hooks.signals;
    signals.insert(signals.end(), info->signals.begin(), info->signals.end());
    auto value = ring_.submit(hooks.waits, signals);
    if (!value) return value.error();
    renderer.after_submit();
    return *value;
}

}  // namespace himalaya::renderer
