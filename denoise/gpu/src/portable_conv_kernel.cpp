// The portable convolution kernel of GpuUnet (shaders/unet_conv.comp).
#include "unet_conv_kernel.h"

#include <algorithm>
#include <cstddef>

namespace himalaya::denoise {
namespace {

constexpr uint32_t kChunk = 16;
constexpr uint32_t kTapWeights = kChunk * kChunk;
constexpr uint32_t kTileW = 16;  // unet_conv.comp workgroup
constexpr uint32_t kTileH = 8;
// The push constants are ConvDispatch up to (excluding) out_blocks.
constexpr uint32_t kPushBytes = offsetof(ConvDispatch, out_blocks);

class PortableConvKernel final : public UnetConvKernel {
public:
    explicit PortableConvKernel(rhi::Pipeline pipeline) : pipeline_(std::move(pipeline)) {}

    // [N-block][K-chunk][tap][16 in][16 out] (16 sub-pixel taps for source 0's chunks in a
    // sub-pixel layer, summed in double, kept fp32), then the bias padded to 16 per N-block.
    std::pair<uint32_t, uint32_t> pack(const UnetConv& conv, const ConvShape& shape,
                                       std::vector<float>& packed) const override {
        const uint32_t chunks = shape.chunks0 + shape.chunks1;
        const uint32_t block_taps = chunk_first_tap(shape, chunks);  // taps per N-block
        const auto weights = uint32_t(packed.size());
        packed.resize(packed.size() + size_t(shape.out_blocks) * block_taps * kTapWeights, 0.0f);
        for (uint32_t nb = 0; nb < shape.out_blocks; ++nb) {
            for (uint32_t kc = 0; kc < chunks; ++kc) {
                const uint32_t taps = chunk_taps(shape, kc);
                float* block =
                    packed.data() + weights + (size_t(nb) * block_taps + chunk_first_tap(shape, kc)) * kTapWeights;
                for (uint32_t ci = 0; ci < kChunk; ++ci) {
                    const uint32_t in =
                        kc < shape.chunks0 ? kc * kChunk + ci : shape.in0 + (kc - shape.chunks0) * kChunk + ci;
                    if (kc < shape.chunks0 ? in >= shape.in0 : in >= conv.in_channels) continue;
                    for (uint32_t co = 0; co < kChunk; ++co) {
                        const uint32_t o = nb * kChunk + co;
                        if (o >= conv.out_channels) continue;
                        for (uint32_t t = 0; t < taps; ++t)
                            block[(t * kChunk + ci) * kChunk + co] =
                                taps == 9 ? conv.weights[(size_t(o) * conv.in_channels + in) * 9 + t]
                                          : float(subpixel_weight(conv, o, in, t));
                    }
                }
            }
        }
        const auto bias = uint32_t(packed.size());
        packed.resize(packed.size() + size_t(shape.out_blocks) * kChunk, 0.0f);
        std::copy(conv.bias.begin(), conv.bias.end(), packed.begin() + bias);
        return {weights, bias};
    }

    void record(VkCommandBuffer cmd, VkDescriptorSet set, const ConvDispatch& d, uint32_t /*variant*/) const override {
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.handle());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_.layout(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipeline_.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, kPushBytes, &d);
        vkCmdDispatch(cmd, (d.width + kTileW - 1) / kTileW, (d.height + kTileH - 1) / kTileH, d.out_blocks);
    }

    [[nodiscard]] const char* name() const override { return "portable"; }

private:
    rhi::Pipeline pipeline_;
};

}  // namespace

Result<std::unique_ptr<UnetConvKernel>> create_portable_conv_kernel(rhi::Context& ctx,
                                                                    const rhi::DescriptorSetLayout& layout) {
    auto pipeline = make_unet_pipeline(ctx, "unet_conv.comp", layout, kPushBytes);
    if (!pipeline) return pipeline.error();
    return std::unique_ptr<UnetConvKernel>(new PortableConvKernel(std::move(*pipeline)));
}

}  // namespace himalaya::denoise
