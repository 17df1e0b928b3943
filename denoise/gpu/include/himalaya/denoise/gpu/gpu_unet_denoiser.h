#pragma once
// The GPU UNet as a DenoiseBackend on host images (CLI, benchmarks, tests): uploads the views into
// storage buffers, records GpuUnet's passes with two timestamps around them, submits, waits and
// reads the output back. For a frame that stays on the GPU, use GpuUnet::add_passes instead.
//
// Threading: like every DenoiseBackend, one thread at a time. It submits to the context's queue
// (Context::submit is internally synchronized) and waits for that submission only.
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/rhi/timestamps.h>

#include <filesystem>
#include <memory>
#include <optional>

namespace himalaya::denoise {

struct GpuUnetDenoiserOptions {
    std::filesystem::path weights;  // a .tza file, or a folder of OIDN weight files
    DenoiseQuality quality = DenoiseQuality::kHigh;
    // The device to run on; null: the backend creates its own context (HIMALAYA_DEVICE,
    // HIMALAYA_VALIDATION apply).
    rhi::Context* context = nullptr;
};

class GpuUnetDenoiser final : public DenoiseBackend {
public:
    // A weights file is loaded and its pipelines built now; a folder is searched per request.
    // kNotFound for missing weights, the errors of Context::create and GpuUnet::create otherwise.
    [[nodiscard]] static Result<std::unique_ptr<GpuUnetDenoiser>> create(GpuUnetDenoiserOptions options);
    ~GpuUnetDenoiser() override;

    [[nodiscard]] std::string_view name() const override { return "unet-gpu"; }
    // Synchronous: upload, record, submit, wait, read back. Cancellation is checked before the
    // submission only (the GPU work is not split).
    [[nodiscard]] Status denoise(const DenoiseRequest& request, const DenoiseControl& control) override;
    // FLOPs of the convolutions on the padded image (no tiling on the GPU).
    [[nodiscard]] double flops(uint32_t width, uint32_t height) const override;
    [[nodiscard]] std::string detail() const override;
    // GPU time of the last denoise's passes (Vulkan timestamps), or 0 when the queue has none.
    [[nodiscard]] double last_gpu_ms() const { return last_gpu_ms_; }
    [[nodiscard]] const GpuUnet* unet() const { return unet_.get(); }

private:
    GpuUnetDenoiser() = default;
    [[nodiscard]] Status prepare(const DenoiseRequest& request);
    [[nodiscard]] Status run(const DenoiseRequest& request, const DenoiseControl& control);

    GpuUnetDenoiserOptions options_;
    std::unique_ptr<rhi::Context> own_context_;
    rhi::Context* ctx_ = nullptr;
    bool folder_ = false;
    std::filesystem::path network_path_;
    std::unique_ptr<GpuUnet> unet_;
    std::optional<rhi::GpuTimer> timer_;
    rhi::Buffer images_[4];  // color, albedo, normal (host-visible inputs), output (readback)
    double last_gpu_ms_ = 0.0;
};

// A GpuUnetDenoiser from the common backend options, on a context of its own: weights as
// create_unet_backend finds them (options.weights, else HIMALAYA_WEIGHTS, else the shipped ones),
// quality parsed the same way. `context` may name a context to share. Not registered in
// create_denoise_backend yet (that is for `--denoise-device`, issue 13).
[[nodiscard]] Result<std::unique_ptr<DenoiseBackend>> create_gpu_unet_backend(const DenoiseBackendOptions& options,
                                                                              rhi::Context* context = nullptr);

}  // namespace himalaya::denoise
