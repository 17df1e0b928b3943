#include <himalaya/denoise/gpu/gpu_unet_stage.h>

#include <himalaya/denoise/gpu/gpu_atrous_stage.h>
#include <himalaya/denoise/unet/unet_weights.h>

namespace himalaya::denoise {

// Buffers and the GpuUnet release through the context's deferred destruction: work recorded with
// them may still be in flight.
GpuUnetStage::~GpuUnetStage() = default;

Result<std::unique_ptr<GpuUnetStage>> GpuUnetStage::create(rhi::Context& ctx, const std::filesystem::path& weights,
                                                           GpuUnetKernel kernel) {
    auto network = UnetNetwork::load(weights);
    if (!network) return network.error();
    auto unet = GpuUnet::create(ctx, std::make_shared<const UnetNetwork>(std::move(*network)), kernel);
    if (!unet) return unet.error();
    std::unique_ptr<GpuUnetStage> stage(new GpuUnetStage());
    stage->ctx_ = &ctx;
    stage->weights_ = weights;
    stage->unet_ = std::move(*unet);
    const uint32_t channels = stage->unet_->network().input_channels();
    stage->images_.emplace(ctx, "unet-gpu", channels >= 6, channels >= 9);
    return stage;
}

std::string GpuUnetStage::detail() const {
    const std::string& note = unet_->kernel_note();
    return "device " + ctx_->info().name + ", " + unet_->kernel_name() + " kernel" +
           (note.empty() ? "" : " (" + note + ")") + ", weights " + weights_.string();
}

uint64_t GpuUnetStage::memory_bytes() const {
    return unet_->weight_bytes() + unet_->arena_bytes() + images_->bytes();
}

Status GpuUnetStage::add_denoise(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) {
    auto req = images_->add_inputs(graph, inputs);
    if (!req) return req.error();
    HIMALAYA_TRY(unet_->add_passes(graph, *req));
    images_->add_end(graph);
    return {};
}

Status GpuUnetStage::add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) {
    return images_->add_copy_result(graph, denoised);
}

double GpuUnetStage::last_gpu_ms() {
    return images_->last_gpu_ms();
}

Result<std::unique_ptr<GpuDenoiseStage>> create_gpu_denoise_stage(rhi::Context& ctx,
                                                                  const DenoiseBackendOptions& options,
                                                                  bool clean_aux) {
    if (options.name == "atrous") {
        auto settings = atrous_settings(options);
        if (!settings) return settings.error();
        auto stage = GpuAtrousStage::create(ctx, *settings, clean_aux);
        if (!stage) return stage.error();
        return std::unique_ptr<GpuDenoiseStage>(std::move(*stage));
    }
    if (options.name != "unet") {
        return make_error(ErrorCode::kUnsupported,
                          "no GPU stage for the '" + options.name + "' denoiser (unet and atrous run on the GPU)");
    }
    HIMALAYA_TRY(validate_backend_options(options));
    auto quality = parse_denoise_quality(options.quality);
    if (!quality) return quality.error();
    UnetFeatures features;
    features.albedo = features.normal = true;
    features.clean_aux = clean_aux;
    auto weights = resolve_unet_weights(options.weights, features, *quality);
    if (!weights) return weights.error();
    auto stage = GpuUnetStage::create(ctx, *weights, unet_kernel_for(*quality));
    if (!stage) return stage.error();
    return std::unique_ptr<GpuDenoiseStage>(std::move(*stage));
}

}  // namespace himalaya::denoise
