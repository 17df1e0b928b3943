#pragma once
// The convolution kernel behind GpuUnet (internal): how a layer's weights are laid out and how one
// layer is dispatched. The portable kernel (shaders/unet_conv.comp) is the only one today; the
// cooperative-matrix fast path of issue 13 implements the same interface and shares everything
// else (program, arena, transforms, graph passes).
#include <himalaya/denoise/unet/unet_network.h>
#include <himalaya/rhi/descriptors.h>
#include <himalaya/rhi/pipeline.h>

#include <memory>
#include <utility>
#include <vector>

namespace himalaya::denoise {

// A layer as the kernel sees it: K-chunks of 16 channels from source 0 (its first `in0` real
// channels; upsampled or not) then from source 1 (the skip: the remaining input channels), and
// N-blocks of 16 output channels. Padded channels have zero weights.
struct ConvShape {
    uint32_t in0 = 0;
    uint32_t chunks0 = 0;
    uint32_t chunks1 = 0;
    uint32_t out_blocks = 0;
};

enum class ConvMode : uint32_t { kStore = 0, kPool = 1, kOutput = 2 };

// One dispatch. Arena and weight offsets are in 4-byte words (an arena pixel of one 16-channel
// block is 8 words of fp16 pairs); sizes are of the convolution.
struct ConvDispatch {
    uint32_t src0, src1, dst, weights, bias, chunks0, chunks1, up0, width, height;
    ConvMode mode;
    uint32_t out_pixel, out_row, image_width, image_height, transfer, hdr;  // kOutput only
    float rcp_norm_scale;
    uint32_t out_half;        // kOutput only: 1 = RGBA fp16 output image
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
    // Binds the kernel and `set` (GpuUnet's set layout) and records one layer.
    virtual void record(VkCommandBuffer cmd, VkDescriptorSet set, const ConvDispatch& dispatch) const = 0;
    // "portable", "coopmat", "coopmat-emulated", "coopmat-acc16" or "coopmat-acc16-emulated".
    [[nodiscard]] virtual const char* name() const = 0;
};

// A compute pipeline of this module's embedded shader `shader` with GpuUnet's set layout and a
// push-constant range of `push_bytes`.
[[nodiscard]] Result<rhi::Pipeline> make_unet_pipeline(rhi::Context& ctx, const char* shader,
                                                       const rhi::DescriptorSetLayout& layout, uint32_t push_bytes);

// shaders/unet_conv_cm.comp: cooperative matrices (fp16 weights, fp32 accumulation, or fp16 with
// `acc16`), or with `emulated` the same kernel's emulated build (plain compute: tests its indexing
// on any device). The real one needs coopmat_support(ctx, acc16) to be fine.
[[nodiscard]] Result<std::unique_ptr<UnetConvKernel>> create_coopmat_conv_kernel(rhi::Context& ctx,
                                                                                 const rhi::DescriptorSetLayout& layout,
                                                                                 bool emulated, bool acc16 = false);

// Whether `ctx` runs the cooperative-matrix kernel: VK_NV_cooperative_matrix enabled (with the
// Vulkan memory model and shaderFloat16), a 16x16x16 fp16 -> fp32 (fp16 with `acc16`) subgroup-scope
// shape, subgroups of 32, enough shared memory. The error says what is missing.
[[nodiscard]] Status coopmat_support(rhi::Context& ctx, bool acc16 = false);

// shaders/unet_conv.comp: shared-memory tiled, fp32 weights and accumulation, fp16 activations.
[[nodiscard]] Result<std::unique_ptr<UnetConvKernel>> create_portable_conv_kernel(
    rhi::Context& ctx, const rhi::DescriptorSetLayout& layout);

}  // namespace himalaya::denoise
