#pragma once
// The GPU UNet as the engine Denoiser's GPU stage (gpu_denoise_stage.h): the path tracer's images
// are copied into device-local buffers (beauty RGBA fp32, albedo and normal RGBA fp16), GpuUnet's
// passes denoise them into an RGBA fp16 result buffer, and add_copy_result copies that into the
// denoised image. Everything is recorded into the host's frame; nothing is read back.
// Memory: 16 + 8 + 8 (inputs, as the network uses them) + 8 (result) B/px, plus GpuUnet's
// activation arena and weights; (re)allocated when the extent changes.
//
// Threading: create on any thread; then one thread (the render thread).
#include <himalaya/denoise/gpu/gpu_stage_images.h>
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/denoise/gpu_denoise_stage.h>

#include <filesystem>
#include <memory>
#include <optional>

namespace himalaya::denoise {

class GpuUnetStage final : public GpuDenoiseStage {
public:
    // Loads `weights` (a .tza file) and builds the GPU UNet on `ctx` with `kernel`.
    [[nodiscard]] static Result<std::unique_ptr<GpuUnetStage>> create(rhi::Context& ctx,
                                                                      const std::filesystem::path& weights,
                                                                      GpuUnetKernel kernel = GpuUnetKernel::kAuto);
    ~GpuUnetStage() override;

    [[nodiscard]] std::string_view name() const override { return "unet-gpu"; }
    [[nodiscard]] std::string detail() const override;
    [[nodiscard]] Status add_denoise(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) override;
    [[nodiscard]] Status add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) override;
    [[nodiscard]] double last_gpu_ms() override;
    [[nodiscard]] uint64_t memory_bytes() const override;
    [[nodiscard]] const GpuUnet& unet() const { return *unet_; }

private:
    GpuUnetStage() = default;

    rhi::Context* ctx_ = nullptr;
    std::filesystem::path weights_;
    std::unique_ptr<GpuUnet> unet_;
    std::optional<GpuStageImages> images_;  // inputs, result, timestamps
};

// DenoiserOptions::gpu_stage_factory for this project's backends: "unet" gets a GpuUnetStage with
// the weights create_unet_backend would use (options.weights, else HIMALAYA_WEIGHTS, else the
// shipped ones; chosen for HDR colour + albedo + normal, clean or noisy aux as `clean_aux` says;
// fp16 accumulators tried first below quality "high": unet_kernel_for);
// "atrous" a GpuAtrousStage with the settings create_atrous_backend would use (gpu_atrous_stage.h);
// every other backend (oidn): kUnsupported (no GPU stage).
[[nodiscard]] Result<std::unique_ptr<GpuDenoiseStage>> create_gpu_denoise_stage(rhi::Context& ctx,
                                                                                const DenoiseBackendOptions& options,
                                                                                bool clean_aux);

}  // namespace himalaya::denoise
