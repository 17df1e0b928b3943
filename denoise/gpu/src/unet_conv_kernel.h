#pragma once
// The convolution kernel behind GpuUnet (internal): how a layer's weights are laid out and how one
// layer is dispatched. The portable kernel (shaders/unet_conv.comp) is the only one today; the
// cooperative-matrix fast path of issue 13 implements the same interface and shares everything
// else (program, arena, transforms, graph passes).
#include <himalaya/denoise/unet/unet_network.h>
#include <himalaya/rhi/descriptors.h>
#include <himalaya/rhi/pipeline.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace himalaya::denoise {

// A layer as the kernel sees it: K-chunks of 16 channels from source 0 (its first `in0` real
// channels; upsampled or not) then from source 1 (the skip: the remaining input channels), and
// N-blocks of 16 output channels. Padded channels have zero weights. `subpixel`: source 0 is a
// nearest 2x upsample, decomposed (below).
struct ConvShape {
    uint32_t in0 = 0;
    uint32_t chunks0 = 0;
    uint32_t chunks1 = 0;
    uint32_t out_blocks = 0;
    bool subpixel = false;
};

// Sub-pixel decomposition of a 3x3 convolution over a nearest 2x upsample: output pixel (x, y) of
// phase (px, py) = (x & 1, y & 1) reads only the 2x2 source pixels (x/2 + px - 1 + tx, y/2 + py - 1 +
// ty), tx, ty in {0, 1}, with the weights of the taps that land on each of them summed (4 MACs
// instead of 9 per channel; the same result but for rounding: each summed weight is rounded once,
// and the sums run in another order). Kernel tap k (0..2) of phase p goes to
// sub-pixel tap (p + k + 1) / 2 - p. The 16 sub-pixel taps of a channel pair are numbered
// ((py * 2 + px) * 2 + ty) * 2 + tx; the zero padding of the upsampled tensor is that of the source.
inline constexpr uint32_t kSubpixelTaps = 16;
[[nodiscard]] inline uint32_t subpixel_tap_of(uint32_t phase, uint32_t k) {
    return (phase + k + 1) / 2 - phase;
}
// Sum, in double, of the weights of `conv` (output o, input i) that land on sub-pixel tap `tap`.
[[nodiscard]] inline double subpixel_weight(const UnetConv& conv, uint32_t o, uint32_t i, uint32_t tap) {
    const uint32_t py = tap >> 3, px = (tap >> 2) & 1, ty = (tap >> 1) & 1, tx = tap & 1;
    double sum = 0.0;
    for (uint32_t ky = 0; ky < 3; ++ky) {
        if (subpixel_tap_of(py, ky) != ty) continue;
        for (uint32_t kx = 0; kx < 3; ++kx)
            if (subpixel_tap_of(px, kx) == tx)
                sum += conv.weights[(size_t(o) * conv.in_channels + i) * 9 + size_t(ky) * 3 + kx];
    }
    return sum;
}
// Taps of K-chunk `kc`, and the tap at which it starts (K-chunks are stored in order).
[[nodiscard]] inline uint32_t chunk_taps(const ConvShape& s, uint32_t kc) {
    return s.subpixel && kc < s.chunks0 ? kSubpixelTaps : 9;
}
[[nodiscard]] inline uint32_t chunk_first_tap(const ConvShape& s, uint32_t kc) {
    const uint32_t taps0 = s.subpixel ? kSubpixelTaps : 9;
    return kc <= s.chunks0 ? kc * taps0 : s.chunks0 * taps0 + (kc - s.chunks0) * 9;
}

enum class ConvMode : uint32_t { kStore = 0, kPool = 1, kOutput = 2 };

// One dispatch. Arena and weight offsets are in 4-byte words (an arena pixel of one 16-channel
// block is 8 words of fp16 pairs); sizes are of the convolution. up0: 0 = source 0 at the
// convolution's resolution, 1 = at half of it, read through a nearest upsample, 2 = at half of it,
// sub-pixel decomposed (ConvShape::subpixel; kStore layers only).
struct ConvDispatch {
    uint32_t src0, src1, dst, weights, bias, chunks0, chunks1, up0, width, height;
    ConvMode mode;
    uint32_t out_pixel, out_row, image_width, image_height, transfer, hdr;  // kOutput only
    float rcp_norm_scale;
    uint32_t out_format;      // kOutput only: GpuUnetImage::format() of the output image
    uint32_t keep_x, keep_y;  // kOutput only: tensor pixel of image pixel out_pixel (tiles)
    uint32_t out_blocks;
};

class UnetConvKernel {
public:
    virtual ~UnetConvKernel() = default;
    // Appends the layer's weights, then its bias, to `packed` in this kernel's layout; returns
    // their offsets (floats).
    virtual std::pair<uint32_t, uint32_t> pack(const UnetConv& conv, const ConvShape& shape,
                                               std::vector<float>& packed) const = 0;
    // Binds the kernel and `set` (GpuUnet's set layout) and records one layer. `variant`: 0 = the
    // kernel's own rule, k = variants()[k - 1] (GpuUnet::tune); an environment override wins.
    virtual void record(VkCommandBuffer cmd, VkDescriptorSet set, const ConvDispatch& dispatch,
                        uint32_t variant) const = 0;
    // The ways this kernel can run any layer with the same packed weights (none: nothing to tune).
    [[nodiscard]] virtual std::vector<std::string> variants() const { return {}; }
    // Builds whatever the variants of `table` need beyond what creation built (load time).
    [[nodiscard]] virtual Status prepare(const std::vector<uint32_t>& /*table*/) { return {}; }
    // "portable", "coopmat", "coopmat-emulated", "coopmat-acc16" or "coopmat-acc16-emulated".
    [[nodiscard]] virtual const char* name() const = 0;
};

// A compute pipeline of this module's embedded shader `shader` with GpuUnet's set layout and a
// push-constant range of `push_bytes`.
[[nodiscard]] Result<rhi::Pipeline> make_unet_pipeline(rhi::Context& ctx, const char* shader,
                                                       const rhi::DescriptorSetLayout& layout, uint32_t push_bytes,
                                                       std::vector<rhi::SpecConstant> constants = {});

// Which extension the fast path's real kernel is built for: VK_NV_cooperative_matrix (glslc) or
// VK_KHR_cooperative_matrix (trixie's glslang; shaders unet_conv_ck_*).
enum class CoopmatApi { kNv, kKhr };
// The one used on `ctx`: HIMALAYA_GPU_UNET_COOPMAT=nv|khr where set (A/B benchmarks), else NV where
// enabled, else KHR.
[[nodiscard]] CoopmatApi coopmat_api(const rhi::Context& ctx);
[[nodiscard]] const char* coopmat_api_name(CoopmatApi api);

// shaders/unet_conv_cm.comp: cooperative matrices (fp16 weights, fp32 accumulation, or fp16 with
// `acc16`) for coopmat_api(ctx), or with `emulated` the same kernel's emulated build (plain
// compute: tests its indexing on any device). The real one needs coopmat_support(ctx, acc16).
// `subpixel`: also the build for sub-pixel layers (unet_conv_cmsub_*; its pipelines are made only
// then: creating pipelines is what a first denoise waits for).
[[nodiscard]] Result<std::unique_ptr<UnetConvKernel>> create_coopmat_conv_kernel(rhi::Context& ctx,
                                                                                 const rhi::DescriptorSetLayout& layout,
                                                                                 bool emulated, bool acc16,
                                                                                 bool subpixel);

// Whether `ctx` runs the cooperative-matrix kernel of `api` (coopmat_api(ctx) by default): the
// extension enabled (with the Vulkan memory model and shaderFloat16), its shaders built, a 16x16x16
// fp16 -> fp32 (fp16 with `acc16`) subgroup-scope shape, subgroups of 32, enough shared memory.
// The error says what is missing.
[[nodiscard]] Status coopmat_support(rhi::Context& ctx, bool acc16 = false);
[[nodiscard]] Status coopmat_support(rhi::Context& ctx, bool acc16, CoopmatApi api);

// shaders/unet_conv.comp: shared-memory tiled, fp32 weights and accumulation, fp16 activations.
[[nodiscard]] Result<std::unique_ptr<UnetConvKernel>> create_portable_conv_kernel(
    rhi::Context& ctx, const rhi::DescriptorSetLayout& layout);

}  // namespace himalaya::denoise
