#include <himalaya/denoise/gpu/gpu_atrous_stage.h>

#include <string>

namespace himalaya::denoise {

// Buffers and the GpuAtrous release through the context's deferred destruction: work recorded
// with them may still be in flight.
GpuAtrousStage::~GpuAtrousStage() = default;

Result<std::unique_ptr<GpuAtrousStage>> GpuAtrousStage::create(rhi::Context& ctx, const AtrousSettings& settings,
                                                               bool clean_aux) {
    auto atrous = GpuAtrous::create(ctx, settings);
    if (!atrous) return atrous.error();
    std::unique_ptr<GpuAtrousStage> stage(new GpuAtrousStage());
    stage->ctx_ = &ctx;
    stage->clean_aux_ = clean_aux;
    stage->atrous_ = std::move(*atrous);
    stage->images_.emplace(ctx, "atrous-gpu", true, true);
    return stage;
}

std::string GpuAtrousStage::detail() const {
    return "device " + ctx_->info().name + ", " + std::to_string(atrous_->settings().iterations) + " passes" +
           (clean_aux_ ? "" : ", noisy aux");
}

uint64_t GpuAtrousStage::memory_bytes() const {
    return atrous_->scratch_bytes() + images_->bytes();
}

Status GpuAtrousStage::add_denoise(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) {
    auto images = images_->add_inputs(graph, inputs);
    if (!images) return images.error();
    GpuAtrousRequest req;
    static_cast<GpuUnetRequest&>(req) = *images;
    req.clean_aux = clean_aux_;
    HIMALAYA_TRY(atrous_->add_passes(graph, req));
    images_->add_end(graph);
    return {};
}

Status GpuAtrousStage::add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) {
    return images_->add_copy_result(graph, denoised);
}

double GpuAtrousStage::last_gpu_ms() {
    return images_->last_gpu_ms();
}

}  // namespace himalaya::denoise
