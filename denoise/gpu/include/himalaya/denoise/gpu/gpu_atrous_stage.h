#pragma once
// The GPU atrous filter as the engine Denoiser's GPU stage (gpu_denoise_stage.h): the path
// tracer's images are copied into device-local buffers (beauty RGBA fp32, albedo and normal RGBA
// fp16), GpuAtrous's passes denoise them into an RGBA fp16 result buffer, and add_copy_result
// copies that into the denoised image. Everything is recorded into the host's frame; nothing is
// read back. Memory: 16 + 8 + 8 + 8 B/px (inputs, result) plus GpuAtrous's 96 B/px of scratch;
// (re)allocated when the extent changes.
//
// Threading: create on any thread; then one thread (the render thread).
#include <himalaya/denoise/gpu/gpu_atrous.h>
#include <himalaya/denoise/gpu/gpu_stage_images.h>
#include <himalaya/denoise/gpu_denoise_stage.h>

#include <memory>
#include <optional>

namespace himalaya::denoise {

class GpuAtrousStage final : public GpuDenoiseStage {
public:
    // Builds the GPU atrous filter on `ctx`; `clean_aux` as DenoiseRequest::clean_aux.
    [[nodiscard]] static Result<std::unique_ptr<GpuAtrousStage>> create(rhi::Context& ctx,
                                                                        const AtrousSettings& settings, bool clean_aux);
    ~GpuAtrousStage() override;

    [[nodiscard]] std::string_view name() const override { return "atrous-gpu"; }
    [[nodiscard]] std::string detail() const override;
    [[nodiscard]] Status add_denoise(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) override;
    [[nodiscard]] Status add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) override;
    [[nodiscard]] double last_gpu_ms() override;
    [[nodiscard]] uint64_t memory_bytes() const override;
    [[nodiscard]] const GpuAtrous& atrous() const { return *atrous_; }

private:
    GpuAtrousStage() = default;

    rhi::Context* ctx_ = nullptr;
    bool clean_aux_ = true;
    std::unique_ptr<GpuAtrous> atrous_;
    std::optional<GpuStageImages> images_;  // inputs, result, timestamps
};

}  // namespace himalaya::denoise
