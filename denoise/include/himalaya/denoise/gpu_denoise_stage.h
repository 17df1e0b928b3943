#pragma once
// A denoiser that runs on the GPU inside the frame (docs/denoiser.md, "GPU backends"): the engine's
// Denoiser records its passes into the frame that traced the samples, instead of reading the images
// back to a worker thread. The result stays in the stage's device memory until the Denoiser records
// its copy into the denoised image, in a later frame, once the timeline says the GPU produced it.
// No staging memory, no host wait, no readback of any image.
//
// Threading: created on any thread (a Denoiser creates it on a helper thread: weights are uploaded
// and pipelines built then); afterwards used from the render thread only.
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/context.h>

#include <functional>
#include <memory>
#include <string>

namespace himalaya::denoise {

// The path tracer's images, imported into the frame's graph: beauty R32G32B32A32_SFLOAT, albedo
// and normal R16G16B16A16_SFLOAT, all width x height and usable as transfer sources.
struct GpuDenoiseInputs {
    graph::ImageId beauty;
    graph::ImageId albedo;
    graph::ImageId normal;
    uint32_t width = 0;
    uint32_t height = 0;
};

class GpuDenoiseStage {
public:
    virtual ~GpuDenoiseStage() = default;
    [[nodiscard]] virtual std::string_view name() const = 0;  // e.g. "unet-gpu"
    [[nodiscard]] virtual std::string detail() const = 0;     // device, weights
    // Adds the passes that denoise the inputs into the stage's result (replacing the previous one;
    // device memory is (re)allocated here when the extent changes, the old through deferred
    // destruction). Errors: kInvalidArgument for formats or extents that do not match.
    [[nodiscard]] virtual Status add_denoise(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) = 0;
    // Adds the copy of the last result into `denoised` (R16G16B16A16_SFLOAT, TRANSFER_DST usage,
    // the extent of that add_denoise). kInvalidOperation before any add_denoise.
    [[nodiscard]] virtual Status add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) = 0;
    // GPU milliseconds (timestamps) of the last add_denoise's passes; call only once the frame that
    // ran them has completed. 0 when the queue has no timestamps.
    [[nodiscard]] virtual double last_gpu_ms() = 0;
    // Device memory held: weights, activations, input and result buffers.
    [[nodiscard]] virtual uint64_t memory_bytes() const = 0;
};

// Makes the GPU stage of backend options.name on `ctx`; kUnsupported when that backend has no GPU
// stage (the Denoiser then runs it on the CPU under device "auto"), other errors as its creation
// reports them (weights missing, ...). `clean_aux`: the albedo/normal the stage will get are
// noise-free (chooses the weights). Must be callable from any thread.
using GpuStageFactory = std::function<Result<std::unique_ptr<GpuDenoiseStage>>(
    rhi::Context& ctx, const DenoiseBackendOptions& options, bool clean_aux)>;

}  // namespace himalaya::denoise
