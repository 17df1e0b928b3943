#pragma once
// The atrous denoiser (atrous_backend.h) on the GPU with Vulkan compute: the CPU backend's filter
// step for step, each pixel summing its taps in the CPU's order, in fp32 (the same exp
// approximation included), so it matches the CPU backend within float rounding. Everything stays on
// the GPU: load and sanitize (NaN/Inf -> 0), OIDN autoexposure (GpuUnet's two shaders, run on the
// sanitized radiance), demodulation, firefly suppression, variance estimate, `iterations` à-trous
// passes, the last of which remodulates into the caller's image: 5 + iterations dispatches (+ 1
// with autoexposure, - 1 without firefly suppression; with no pass the output step is a dispatch
// of its own), one per graph pass. No shared memory, no subgroup operations:
// it runs on any Vulkan 1.3 device, lavapipe included.
//
// The variance pass stores the guide weights of each pixel's 3x3 neighbours (the guides do not
// change between passes), which the à-trous passes read instead of recomputing them; the normal
// weight's power is a specialization constant (variance and pass pipelines built for the clean and
// the noisy-aux power).
//
// Memory: 96 B/px of scratch (two fp32 RGBA+variance radiance buffers, albedo and normal guides,
// the 3x3 guide weights), (re)allocated when the extent changes, plus the autoexposure bins.
//
// Threading: create, add_passes and record on one thread (the render thread); not thread-safe. It
// may be destroyed while work it recorded is pending: buffers, pipelines and the descriptor pool
// are released through Context::defer_destroy.
#include <himalaya/denoise/atrous_backend.h>
#include <himalaya/denoise/gpu/gpu_unet.h>

#include <memory>

namespace himalaya::denoise {

// One denoise: the images and options of a GPU UNet request (storage buffers, RGBA or packed RGB,
// fp32 or fp16, or sampled-image inputs; the output may be the colour buffer), plus how far the
// guides are trusted.
struct GpuAtrousRequest : GpuUnetRequest {
    bool clean_aux = true;  // false: normal power / 4, albedo sigma x 2.5 (as DenoiseRequest::clean_aux)
};

class GpuAtrous {
public:
    // Builds the pipelines. `settings.threads` is ignored; iterations are capped at 12 as on the CPU.
    [[nodiscard]] static Result<std::unique_ptr<GpuAtrous>> create(rhi::Context& ctx, const AtrousSettings& settings);
    ~GpuAtrous();
    GpuAtrous(const GpuAtrous&) = delete;
    GpuAtrous& operator=(const GpuAtrous&) = delete;

    // Adds the denoise's compute passes to `graph` (the graph derives every barrier); scratch is
    // (re)allocated here when the extent changes. kInvalidArgument for an empty image, a missing
    // colour, output or state, a normal without albedo, a buffer too small, hdr with srgb, or an
    // input_scale that is neither NaN nor finite and > 0 (validate_request's rules); kUnsupported
    // when a buffer exceeds maxStorageBufferRange.
    [[nodiscard]] Status add_passes(graph::RenderGraph& graph, const GpuAtrousRequest& request);
    // Records the whole denoise into `cmd` through a graph of its own (never submits, never waits);
    // null states are treated as in GpuUnet::record.
    [[nodiscard]] Status record(VkCommandBuffer cmd, const GpuAtrousRequest& request);

    [[nodiscard]] const AtrousSettings& settings() const { return settings_; }
    // Bytes of the scratch buffers last allocated.
    [[nodiscard]] uint64_t scratch_bytes() const;
    // Compute dispatches per denoise.
    [[nodiscard]] size_t dispatch_count(bool autoexposure) const;

private:
    GpuAtrous() = default;
    [[nodiscard]] Status ensure_size(uint32_t width, uint32_t height, uint32_t bins);

    rhi::Context* ctx_ = nullptr;
    AtrousSettings settings_;
    rhi::DescriptorSetLayout set_layout_;
    std::unique_ptr<InputImageSpares> spares_;  // placeholder image and sampler (caller_images.h)
    rhi::Pipeline load_;
    rhi::Pipeline load_img_;  // built with UNET_IMAGE_INPUTS
    rhi::Pipeline exposure_bins_;
    rhi::Pipeline exposure_;
    rhi::Pipeline demodulate_;
    rhi::Pipeline fireflies_;
    rhi::Pipeline variance_[2];  // [clean_aux ? 0 : 1]: the normal power of each
    rhi::Pipeline pass_[2];
    rhi::Pipeline final_pass_[2];  // the last à-trous pass writing the caller's image (atrous_pass_final.comp)
    rhi::Pipeline output_;

    uint32_t width_ = 0;
    uint32_t height_ = 0;
    uint32_t bins_ = 0;
    rhi::Buffer radiance_[2];  // ping-pong, vec4(r, g, b, variance) per pixel
    graph::ResourceState radiance_states_[2];
    rhi::Buffer guides_;  // (albedo, 0), (normal, valid) per pixel
    graph::ResourceState guides_state_;
    rhi::Buffer weights_;  // the 8 guide weights of the 3x3 neighbours per pixel (-1: outside)
    graph::ResourceState weights_state_;
    rhi::Buffer state_;  // input/output scale + autoexposure bins (common/unet.glsl's layout)
    graph::ResourceState state_state_;
    rhi::DescriptorPool pool_;  // of the sets last written; replaced (deferred) by the next call
};

}  // namespace himalaya::denoise
