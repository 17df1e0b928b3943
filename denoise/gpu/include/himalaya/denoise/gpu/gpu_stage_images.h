#pragma once
// What this module's GPU denoise stages (gpu_denoise_stage.h) share: the path tracer's images
// given to the filter as sampled images where the graph knows them to be sampleable (a view and
// SAMPLED usage, as the Renderer imports them), else copied into device-local storage buffers
// (beauty RGBA fp32; albedo and normal RGBA fp16, those the filter uses); an RGBA fp16 result
// buffer the filter writes, two timestamps around the stage's passes, and the copy of the result
// into the denoised image. Memory: 8 B/px (the result), + 16 (+ 8 + 8) B/px when copying,
// (re)allocated when the extent or the path changes, the old buffers through deferred destruction.
//
// Threading: create on any thread; then one thread (the render thread).
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/denoise/gpu_denoise_stage.h>
#include <himalaya/rhi/timestamps.h>

#include <optional>
#include <string>

namespace himalaya::denoise {

class GpuStageImages {
public:
    // `name` prefixes the passes and buffers ("unet-gpu"); `albedo` / `normal`: the filter reads
    // them. Timestamps when the queue has them.
    GpuStageImages(rhi::Context& ctx, std::string name, bool albedo, bool normal);

    // Checks the inputs' formats and extents, (re)allocates the buffers, adds the first timestamp
    // and, where the inputs are not sampleable, the image -> buffer copies. Returns the filter's
    // request: HDR colour, automatic exposure, the inputs (graph images, or the buffers with their
    // states), the result buffer as the (fp16) output. kInvalidArgument for formats or extents that
    // do not match.
    [[nodiscard]] Result<GpuUnetRequest> add_inputs(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs);
    // After the filter's passes: the second timestamp; the result is then the one to copy.
    void add_end(graph::RenderGraph& graph);
    // GpuDenoiseStage::add_copy_result.
    [[nodiscard]] Status add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised);
    // GpuDenoiseStage::last_gpu_ms: the time between the two timestamps.
    [[nodiscard]] double last_gpu_ms();
    // Bytes of the buffers held.
    [[nodiscard]] uint64_t bytes() const;

private:
    [[nodiscard]] Status ensure_buffers(uint32_t width, uint32_t height, bool sampled);

    rhi::Context* ctx_ = nullptr;
    std::string name_;
    bool used_[4] = {true, false, false, true};  // color, albedo, normal, result
    std::optional<rhi::GpuTimer> timer_;
    uint32_t width_ = 0;
    uint32_t height_ = 0;
    bool has_result_ = false;
    bool sampled_ = false;   // the inputs are sampled, not copied (no input buffers)
    rhi::Buffer images_[4];  // color (fp32), albedo, normal (fp16), result (fp16)
    graph::ResourceState states_[4];
};

}  // namespace himalaya::denoise
