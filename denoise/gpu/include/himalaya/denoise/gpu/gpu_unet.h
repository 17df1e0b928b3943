#pragma once
// The OIDN UNet (any TZA: unet, unet_small, unet_large, 3/6/9 inputs) run on the GPU with Vulkan
// compute: fp16 activations (192 B/px at the arena's peak for `unet`), fp32 accumulation, so it
// matches the CPU `unet` backend within fp16 rounding. Two convolution kernels (GpuUnetKernel): the
// fast path on cooperative matrices and a portable one (plain shared-memory tiled compute).
// Everything stays on the GPU: autoexposure, input transform, 16 (or 19) convolution dispatches
// with pooling, upsampling and concatenation fused, the output transform fused into the last one.
// docs/gpu-unet.md describes the design.
//
// Threading: create, add_passes and record on one thread (the render thread); the object is not
// thread-safe. It may be destroyed while work it recorded is still pending: its buffers,
// pipelines and descriptor pool are released through Context::defer_destroy.
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/denoise/unet/unet_network.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/descriptors.h>
#include <himalaya/rhi/pipeline.h>
#include <himalaya/rhi/timestamps.h>

#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace himalaya::denoise {

class UnetConvKernel;     // the convolution kernel (internal)
struct InputImageSpares;  // placeholders of the sampled-image input bindings (internal)

// Two RGBA fp32 images of one denoise against each other by OIDN's --ref rule (RGB only):
// relErr = |a - e| / (|a| + |e| + 0.01), an outlier where |a - e| > 0.02 and relErr > 0.05 or where
// either value is not finite.
struct KernelAgreement {
    double mean_rel = 0.0;
    size_t outliers = 0;
    // The bound the GPU kernels keep against each other and the CPU network: mean relErr <= 0.005
    // (fp16 activations on random He-scaled weights; OIDN asks 0.003 of trained ones), no outlier.
    static constexpr double kMaxMeanRel = 0.005;
    [[nodiscard]] bool agree(double max_mean_rel = kMaxMeanRel) const {
        return mean_rel <= max_mean_rel && outliers == 0;
    }
};
[[nodiscard]] KernelAgreement compare_kernel_outputs(const std::vector<float>& actual,
                                                     const std::vector<float>& expected);

// An image in a storage buffer (usage STORAGE_BUFFER): RGBA fp32 (16 B/px), RGBA fp16 (`half`, 8
// B/px: the layout of a copy of an R16G16B16A16_SFLOAT image), or packed RGB (`rgb`: 12 B/px fp32,
// 6 B/px fp16, OIDN's FLOAT3 / HALF3); pixel (x, y) is the texel at index first_pixel + y *
// row_pixels + x. Only RGB is read; RGBA output gets alpha 1 (fp16 output is clamped to the finite
// range, so it never holds Inf). Packed RGB fp16 pixels share 4-byte words with their neighbours:
// the shaders read and write whole words (the neighbour's half left as it was, through atomics), so
// such a buffer's `size` must cover the last pixel's word (bytes_needed rounds up to 4).
//
// Inputs (colour, albedo, normal; not the output) may instead be sampled images, read with
// texelFetch: pixel (x, y) is texel (x, y) of mip 0 of the view, in any float format the device
// samples (R32G32B32A32_SFLOAT, R16G16B16A16_SFLOAT, B10G11R11_UFLOAT, R8G8B8A8_UNORM, ...; the
// image needs SAMPLED usage, at least width x height texels, at most 65535 on a side). No copy,
// no buffer: the engine's stage reads the path tracer's images this way. Either `image` (its
// `view` set; add_passes imports it with `state`, whose layout it keeps across frames; record()
// takes a null state as "already in SHADER_READ_ONLY_OPTIMAL and visible") or `graph_image`, an
// image the caller already imported into the graph given to add_passes (not record()).
struct GpuUnetImage {
    VkBuffer buffer = VK_NULL_HANDLE;  // VK_NULL_HANDLE (and no image): absent (albedo, normal)
    VkDeviceSize size = 0;             // bytes of the buffer
    uint32_t first_pixel = 0;
    uint32_t row_pixels = 0;  // 0: the request's width
    // Last access of the buffer (or image), carried across frames by its owner (see
    // graph::ResourceState). Required by add_passes; record() treats null as "made visible by the
    // caller" and leaves synchronization with later uses to the caller (the output is read as well
    // as written, for the packed fp16 atomics: make earlier accesses visible to compute-shader
    // reads and writes).
    graph::ResourceState* state = nullptr;
    bool half = false;             // fp16 channels instead of fp32
    bool rgb = false;              // packed RGB texels instead of RGBA
    graph::ImportedImage image{};  // a sampled image instead of a buffer (view set)
    graph::ImageId graph_image{};  // add_passes only: an image already in its graph, sampled

    [[nodiscard]] bool is_image() const {
        return image.image != VK_NULL_HANDLE || image.view != VK_NULL_HANDLE || graph_image.valid();
    }
    [[nodiscard]] bool present() const { return buffer != VK_NULL_HANDLE || is_image(); }
    [[nodiscard]] uint32_t texel_bytes() const { return (half ? 2u : 4u) * (rgb ? 3u : 4u); }
    // The shaders' format code (common/unet.glsl UNET_FORMAT): bit 0 fp16, bit 1 packed RGB, bit 2
    // a sampled image.
    [[nodiscard]] uint32_t format() const { return is_image() ? 4u : (half ? 1u : 0u) | (rgb ? 2u : 0u); }
    // The shaders' row stride and index of pixel (x, y) (an image's index is y * 65536 + x).
    [[nodiscard]] uint32_t row_stride(uint32_t width) const {
        return is_image() ? 65536u : row_pixels ? row_pixels : width;
    }
    [[nodiscard]] uint32_t pixel_index(uint32_t x, uint32_t y, uint32_t width) const {
        return (is_image() ? 0u : first_pixel) + y * row_stride(width) + x;
    }
    // Bytes from the buffer's start through the last pixel of a width x height image (whole words).
    [[nodiscard]] uint64_t bytes_needed(uint32_t width, uint32_t height) const;
};
// Checks one image of a request (`who`: "gpu unet", `name`: "color"): a state, a row at least
// `width` wide, a buffer large enough (kInvalidArgument, naming the bytes held and needed) and
// within maxStorageBufferRange (kUnsupported). A sampled image (`image`, filled from the graph for
// a graph_image): an image and a view, SAMPLED usage where `usage` says it, one of
// sampled_input_formats(), at least width x height (kInvalidArgument); a request above 65535 px a
// side (kUnsupported: the shaders' texel index).
[[nodiscard]] Status check_gpu_image(const GpuUnetImage& image, const char* who, const char* name, uint32_t width,
                                     uint32_t height, uint64_t max_storage_range);
// The formats a sampled-image input may have: float and normalized colour formats (integer
// formats cannot be read as floats; an *_SRGB view is read as linear values).
[[nodiscard]] std::span<const VkFormat> sampled_input_formats();

// One denoise. The output may be the color buffer (in place).
struct GpuUnetRequest {
    GpuUnetImage color;
    GpuUnetImage albedo;
    GpuUnetImage normal;
    GpuUnetImage output;
    uint32_t width = 0;
    uint32_t height = 0;
    bool hdr = true;    // color is linear HDR (PU transfer); else LDR (sRGB transfer)
    bool srgb = false;  // LDR color already sRGB-encoded (linear transfer); only with hdr = false
    // NaN: automatic exposure computed on the GPU (hdr), or 1 (LDR).
    float input_scale = std::numeric_limits<float>::quiet_NaN();
    // Tiles (OIDN's rule, plan_unet_tiles: overlap 96 / 112, 16-px aligned) when the activation
    // arena of the whole image exceeds this many bytes; 0: the device's maxStorageBufferRange. The
    // overlap covers the network's receptive field, so tiled output is bit-identical to untiled.
    // Exposure is computed once on the whole image. With several tiles the output must not alias
    // an input (kInvalidArgument).
    uint64_t max_arena_bytes = 0;
    uint32_t min_tile = 0;  // smallest tile side; 0: OIDN's max(4 x overlap, 768)
};

// One convolution layer's tuning (GpuUnet::tune): the kernel variant kept and each one's GPU time.
struct GpuUnetLayerTuning {
    std::string layer;       // e.g. "dec_conv1a"
    uint32_t variant = 0;    // 1-based index into GpuUnet::variants()
    std::vector<double> ms;  // per variant: median GPU ms over the repeats
};

// The convolution kernel. Both share everything else (program, arena, transforms, passes).
enum class GpuUnetKernel {
    kAuto,                  // kCoopmat where the device runs it and it passes its check at creation, else kPortable
    kAutoAcc16,             // kCoopmatAcc16 where it runs and passes the check, else as kAuto (OIDN's balanced)
    kPortable,              // shared-memory tiled plain compute, fp32 weights: any Vulkan 1.3 device
    kCoopmat,               // cooperative matrices (VK_NV_cooperative_matrix), fp16 weights, fp32 accumulation
    kCoopmatEmulated,       // the fast-path kernel's emulated build: its indexing on any device (tests)
    kCoopmatAcc16,          // kCoopmat with fp16 accumulators (half the registers; OIDN's below high quality)
    kCoopmatAcc16Emulated,  // its emulated build (accumulators rounded to fp16 after every step)
};

// The kernel choice for a quality level: kAuto for "high", kAutoAcc16 below it (OIDN runs fp16
// accumulation below its high quality).
[[nodiscard]] inline GpuUnetKernel unet_kernel_for(DenoiseQuality quality) {
    return quality == DenoiseQuality::kHigh ? GpuUnetKernel::kAuto : GpuUnetKernel::kAutoAcc16;
}

class GpuUnet {
public:
    // Builds the pipelines and uploads the repacked weights (one submission, waited for: creation
    // is not per frame). kUnsupported when the network's program has a shape this kernel cannot
    // fuse (never for OIDN's networks), or kCoopmat on a context without it (the message says why).
    // kAuto: create_checked(kCoopmat) where coopmat_supported(ctx), else the portable kernel.
    // kAutoAcc16: create_checked({kCoopmatAcc16, kCoopmat}) where the device has fp16
    // accumulators (on the H100 10.6 instead of 16.5 ms at 1080p; docs/gpu-unet.md), else kAuto.
    // HIMALAYA_GPU_UNET_KERNEL=portable|coopmat|coopmat-acc16|emulated overrides kAuto (benchmarks,
    // triage; no check).
    [[nodiscard]] static Result<std::unique_ptr<GpuUnet>> create(rhi::Context& ctx,
                                                                 const std::shared_ptr<const UnetNetwork>& network,
                                                                 GpuUnetKernel kernel = GpuUnetKernel::kAuto);
    // Creates `candidate` and the portable kernel, denoises the same probe (probe(), probe_size
    // squared) with both, and keeps the candidate when the two agree (KernelAgreement::agree with
    // `max_mean_rel`), else the portable one — also when the candidate cannot be created or run
    // here; kernel_note() says which and why. Waits for the GPU (creation time).
    [[nodiscard]] static Result<std::unique_ptr<GpuUnet>> create_checked(
        rhi::Context& ctx, const std::shared_ptr<const UnetNetwork>& network, GpuUnetKernel candidate,
        uint32_t probe_size = 64, double max_mean_rel = KernelAgreement::kMaxMeanRel);
    // The same with candidates tried in order: the first that agrees is kept, else the portable
    // kernel; kernel_note() says what happened to each ("; "-separated).
    [[nodiscard]] static Result<std::unique_ptr<GpuUnet>> create_checked(
        rhi::Context& ctx, const std::shared_ptr<const UnetNetwork>& network, std::span<const GpuUnetKernel> candidates,
        uint32_t probe_size = 64, double max_mean_rel = KernelAgreement::kMaxMeanRel);
    // Whether `ctx` runs kCoopmat, or with `acc16` kCoopmatAcc16 (the error says what is missing).
    [[nodiscard]] static Status coopmat_supported(rhi::Context& ctx, bool acc16 = false);
    ~GpuUnet();
    GpuUnet(const GpuUnet&) = delete;
    GpuUnet& operator=(const GpuUnet&) = delete;

    // Adds the denoise's compute passes to `graph` (one per dispatch; the graph derives every
    // barrier). The arena is (re)allocated here when the padded size changes. kInvalidArgument for
    // a missing image, a missing state, or inputs that do not match the network's channels;
    // kUnsupported when a buffer exceeds the device's maxStorageBufferRange.
    [[nodiscard]] Status add_passes(graph::RenderGraph& graph, const GpuUnetRequest& request);
    // Records the whole denoise into `cmd` through a graph of its own (never submits, never waits).
    [[nodiscard]] Status record(VkCommandBuffer cmd, const GpuUnetRequest& request);

    [[nodiscard]] const UnetNetwork& network() const { return *network_; }
    // The kernel chosen at create: "portable", "coopmat", "coopmat-emulated", "coopmat-acc16" or
    // "coopmat-acc16-emulated".
    [[nodiscard]] const char* kernel_name() const;
    // How the kernel was chosen: create_checked's result ("coopmat: agrees with the portable kernel
    // on a 64x64 probe (mean relErr 2e-4, 0 outliers)"), or "" when asked for by name.
    [[nodiscard]] const std::string& kernel_note() const { return kernel_note_; }
    // Denoises a deterministic synthetic HDR image of width x height (smooth structure times noise,
    // every input the network takes, automatic exposure) and reads back its RGBA fp32 result. Waits for
    // the GPU: for checks and benchmarks, not per frame.
    [[nodiscard]] Result<std::vector<float>> probe(uint32_t width, uint32_t height);
    // The ways the kernel can run a layer: "rows 2", "rows 4" (16-pixel fragment rows per subgroup)
    // for the fast path; none for the portable kernel.
    [[nodiscard]] std::vector<std::string> variants() const;
    // Times every variant of every layer on a probe of width x height (a timestamp before and after
    // each layer's dispatch; `repeats` runs per variant, the median) and keeps the fastest per layer
    // for every later run, at any size. Waits for the GPU (load time, not per frame). kUnsupported
    // when the kernel has no variants or the queue no timestamps; kInvalidArgument for a size that
    // would be tiled (tune at the size you denoise, up to the arena cap) or repeats == 0.
    [[nodiscard]] Result<std::vector<GpuUnetLayerTuning>> tune(uint32_t width, uint32_t height, uint32_t repeats = 3);
    // The variant each layer runs (0: the kernel's rule, by layer size), in layer order; a table
    // tuned earlier can be set back (kInvalidArgument for a wrong count or an unknown variant).
    [[nodiscard]] const std::vector<uint32_t>& layer_variants() const { return layer_variants_; }
    [[nodiscard]] Status set_layer_variants(std::vector<uint32_t> variants);
    // Bytes of the repacked weights on the device, and of the activation arena last allocated.
    [[nodiscard]] uint64_t weight_bytes() const { return weights_.size(); }
    [[nodiscard]] uint64_t arena_bytes() const { return arena_.valid() ? arena_.size() : 0; }
    // Arena bytes a padded_width x padded_height run (multiples of 16) needs.
    [[nodiscard]] uint64_t plan_arena_bytes(uint32_t padded_width, uint32_t padded_height) const;
    // FLOPs the convolutions execute on a padded_width x padded_height run: channels padded to 16,
    // 4 taps per pixel instead of 9 on the sub-pixel decomposed sources (network().flops() counts
    // the dense network).
    [[nodiscard]] double executed_flops(uint32_t padded_width, uint32_t padded_height) const;
    // Whether the upsampled layers run sub-pixel decomposed (the default; HIMALAYA_GPU_UNET_SUBPIXEL=0:
    // the upsample is read through the loads).
    [[nodiscard]] bool subpixel() const;
    // Compute dispatches per denoise of one tile (autoexposure included when it runs).
    [[nodiscard]] size_t dispatch_count(bool autoexposure) const;
    // Tiles of the last add_passes / record (1 when untiled).
    [[nodiscard]] size_t last_tile_count() const { return last_tile_count_; }

    struct Layer;   // one fused convolution (defined in gpu_unet.cpp)
    struct Tensor;  // one activation tensor of the arena

private:
    GpuUnet() = default;
    [[nodiscard]] Status ensure_size(uint32_t padded_width, uint32_t padded_height, uint32_t bins);
    // The probe's images (deterministic synthetic inputs, host-visible) and its request.
    struct ProbeImages;
    [[nodiscard]] std::vector<std::string> layer_names() const;
    [[nodiscard]] Status prepare_variants(const std::vector<uint32_t>& table);
    [[nodiscard]] Result<std::unique_ptr<ProbeImages>> make_probe(uint32_t width, uint32_t height);

    rhi::Context* ctx_ = nullptr;
    std::shared_ptr<const UnetNetwork> network_;
    std::vector<Layer> layers_;
    std::vector<Tensor> tensors_;  // tensors_[0] is the network input

    rhi::DescriptorSetLayout set_layout_;
    std::unique_ptr<UnetConvKernel> conv_;
    std::string kernel_note_;
    std::vector<uint32_t> layer_variants_;  // per layer, 0 = the kernel's rule
    // While tune() runs: timestamps 2k and 2k + 1 around layer k of the first tile.
    const rhi::GpuTimer* layer_timer_ = nullptr;
    std::unique_ptr<InputImageSpares> spares_;  // placeholder image and sampler (caller_images.h)
    rhi::Pipeline input_;
    rhi::Pipeline input_img_;  // built with UNET_IMAGE_INPUTS: for requests with an image input
    rhi::Pipeline exposure_bins_;
    rhi::Pipeline exposure_bins_img_;
    rhi::Pipeline exposure_;
    rhi::Buffer weights_;
    graph::ResourceState weights_state_;

    uint32_t padded_width_ = 0;
    uint32_t padded_height_ = 0;
    uint32_t bins_ = 0;
    std::vector<uint64_t> tensor_offsets_;  // 4-byte words, per arena tensor, for the current size
    size_t last_tile_count_ = 0;
    rhi::Buffer arena_;
    graph::ResourceState arena_state_;
    rhi::Buffer state_;  // input/output scale + autoexposure bins
    graph::ResourceState state_state_;
    rhi::DescriptorPool pool_;  // of the set last written; replaced (deferred) by the next call
};

}  // namespace himalaya::denoise
