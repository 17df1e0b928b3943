// The fast-path convolution kernel of GpuUnet (shaders/unet_conv_cm.comp): cooperative matrices
// (VK_NV_ or VK_KHR_cooperative_matrix, fp16 x fp16 -> fp32 or fp16, 16x16x16), or the same
// kernel's emulated build; each variant built for plain and for sub-pixel layers.
#include <himalaya/base/half.h>
#include <himalaya/rhi/khr_cooperative_matrix.h>
#include <himalaya/shaders_denoise_gpu.h>

#include "unet_conv_kernel.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <string>

namespace himalaya::denoise {
namespace {

constexpr uint32_t kChunk = 16;
constexpr uint32_t kTileWords = kChunk * kChunk / 2;  // a 16x16 fp16 tile
constexpr uint32_t kBiasWords = kChunk * kChunk;      // a 16x16 fp32 tile
constexpr uint32_t kTileW = 32;                       // pixels per workgroup along x

// One unsigned word per pair of fp16 values, stored in the float vector the weights travel in.
void put_word(std::vector<float>& packed, size_t at, uint32_t word) {
    std::memcpy(&packed[at], &word, sizeof(word));
}

uint32_t env_choice(const char* name, uint32_t a, uint32_t b) {
    const char* v = std::getenv(name);
    if (!v) return 0;
    const auto n = uint32_t(std::strtoul(v, nullptr, 10));
    return n == a || n == b ? n : 0;
}

class CoopmatConvKernel final : public UnetConvKernel {
public:
    CoopmatConvKernel(std::array<rhi::Pipeline, 16> pipelines, std::string name, uint32_t rows, uint32_t nf)
        : pipelines_(std::move(pipelines)), name_(std::move(name)), force_rows_(rows), force_nf_(nf) {}

    // [K-chunk][tap][N-block padded to NF][16 in][16 out] fp16 (16 sub-pixel taps for source 0's
    // chunks in a sub-pixel layer: sums in double, rounded to fp16 through fp32), then
    // [N-block][16 rows][16] fp32 bias (the row repeated: the accumulators start from it). 16-byte
    // aligned.
    std::pair<uint32_t, uint32_t> pack(const UnetConv& conv, const ConvShape& shape,
                                       std::vector<float>& packed) const override {
        const uint32_t chunks = shape.chunks0 + shape.chunks1;
        const uint32_t blocks = padded_blocks(shape.out_blocks);
        packed.resize((packed.size() + 3) / 4 * 4, 0.0f);
        const auto weights = uint32_t(packed.size());
        packed.resize(packed.size() + size_t(chunk_first_tap(shape, chunks)) * blocks * kTileWords, 0.0f);
        for (uint32_t kc = 0; kc < chunks; ++kc) {
            const uint32_t taps = chunk_taps(shape, kc);
            for (uint32_t t = 0; t < taps; ++t) {
                for (uint32_t nb = 0; nb < blocks; ++nb) {
                    const size_t tile = weights + (size_t(chunk_first_tap(shape, kc) + t) * blocks + nb) * kTileWords;
                    for (uint32_t ci = 0; ci < kChunk; ++ci) {
                        const uint32_t in =
                            kc < shape.chunks0 ? kc * kChunk + ci : shape.in0 + (kc - shape.chunks0) * kChunk + ci;
                        const bool real_in = kc < shape.chunks0 ? in < shape.in0 : in < conv.in_channels;
                        for (uint32_t co = 0; co < kChunk; co += 2) {
                            uint16_t h[2] = {0, 0};
                            for (uint32_t k = 0; k < 2; ++k) {
                                const uint32_t o = nb * kChunk + co + k;
                                if (!real_in || o >= conv.out_channels) continue;
                                h[k] = base::float_to_half(
                                    taps == 9 ? conv.weights[(size_t(o) * conv.in_channels + in) * 9 + t]
                                              : float(subpixel_weight(conv, o, in, t)));
                            }
                            put_word(packed, tile + (ci * kChunk + co) / 2, uint32_t(h[0]) | (uint32_t(h[1]) << 16));
                        }
                    }
                }
            }
        }
        const auto bias = uint32_t(packed.size());
        packed.resize(packed.size() + size_t(blocks) * kBiasWords, 0.0f);
        for (uint32_t o = 0; o < conv.out_channels; ++o) {
            const uint32_t nb = o / kChunk;
            for (uint32_t row = 0; row < kChunk; ++row)
                packed[bias + size_t(nb) * kBiasWords + size_t(row) * kChunk + o % kChunk] = conv.bias[o];
        }
        return {weights, bias};
    }

    void record(VkCommandBuffer cmd, VkDescriptorSet set, const ConvDispatch& d, uint32_t variant) const override {
        const uint32_t nf = nf_of(d.out_blocks);
        // The rule (variant 0), from the H100's per-layer tuning (docs/gpu-unet.md): the register
        // prefetch everywhere; rows 4 (16-row workgroups, weights read half as often) for layers of
        // at least 100k pixels (a quarter of 1080p and up) with two N-blocks per workgroup or the
        // output layer, rows 2 (more workgroups) for the rest.
        const bool output = d.mode == ConvMode::kOutput;
        const bool large = uint64_t(d.width) * d.height >= 100000;
        uint32_t rows = large && (nf == 2 || output) ? 4 : 2;
        bool prefetch = true;
        if (variant >= 1 && variant <= 4) {  // variants(), in order
            rows = (variant - 1) % 2 == 0 ? 2 : 4;
            prefetch = variant >= 3;
        }
        if (force_rows_) rows = force_rows_;
        const bool sub = d.up0 == 2;  // a sub-pixel layer: the CM_SUBPIXEL build
        const rhi::Pipeline& pipeline =
            pipelines_[(sub ? 8 : 0) + (prefetch ? 4 : 0) + (rows == 4 ? 2 : 0) + (nf == 2 ? 1 : 0)];
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.handle());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.layout(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipeline.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(ConvDispatch), &d);
        vkCmdDispatch(cmd, (d.width + kTileW - 1) / kTileW, (d.height + 4 * rows - 1) / (4 * rows),
                      (d.out_blocks + nf - 1) / nf);
    }

    [[nodiscard]] const char* name() const override { return name_.c_str(); }
    // Rows of 16-pixel fragments per subgroup: 2 (8-row workgroups, more of them) or 4 (16 rows,
    // weights read half as often).
    // "prefetch": each dense chunk's tile and weights are read into registers while the previous
    // chunk's MMAs run (more registers, global latency hidden).
    [[nodiscard]] std::vector<std::string> variants() const override {
        return {"rows 2", "rows 4", "rows 2 prefetch", "rows 4 prefetch"};
    }

private:
    // Two N-blocks per workgroup where the layer has an even count (no padded work), else one.
    uint32_t nf_of(uint32_t out_blocks) const {
        if (force_nf_) return force_nf_;
        return out_blocks % 2 == 0 ? 2 : 1;
    }
    uint32_t padded_blocks(uint32_t out_blocks) const {
        const uint32_t nf = nf_of(out_blocks);
        return (out_blocks + nf - 1) / nf * nf;
    }

    // (plain, prefetch) x rows 2 / 4 x NF 1 / 2 for plain layers, then the same for sub-pixel ones.
    std::array<rhi::Pipeline, 16> pipelines_;
    std::string name_;
    uint32_t force_rows_;
    uint32_t force_nf_;
};

}  // namespace

// The four pipelines (rows 2 / 4 x NF 1 / 2) of one build: "" or the prefetch one ("_p").
Status make_pipelines(rhi::Context& ctx, const rhi::DescriptorSetLayout& layout, const char* prefix, bool acc16,
                      const char* build, rhi::Pipeline* out) {
    for (const char* variant : {"r2_n1", "r2_n2", "r4_n1", "r4_n2"}) {
        const std::string shader = std::string(prefix) + variant + (acc16 ? "_h" : "") + build + ".comp";
        auto pipeline = make_unet_pipeline(ctx, shader.c_str(), layout, sizeof(ConvDispatch));
        if (!pipeline) return pipeline.error();
        *out++ = std::move(*pipeline);
    }
    return {};
}

Result<std::unique_ptr<UnetConvKernel>> create_coopmat_conv_kernel(rhi::Context& ctx,
                                                                   const rhi::DescriptorSetLayout& layout,
                                                                   bool emulated, bool acc16, bool subpixel) {
    std::array<rhi::Pipeline, 16> pipelines;  // plain, prefetch; then the sub-pixel layers' (if any)
    const bool khr = !emulated && coopmat_api(ctx) == CoopmatApi::kKhr;
    const std::string base = emulated ? "unet_conv_em" : khr ? "unet_conv_ck" : "unet_conv_cm";
    const std::string prefix = base + "_";
    const std::string sub_prefix = base + "sub_";  // the sub-pixel layers' build
    HIMALAYA_TRY(make_pipelines(ctx, layout, prefix.c_str(), acc16, "", pipelines.data()));
    HIMALAYA_TRY(make_pipelines(ctx, layout, prefix.c_str(), acc16, "_p", pipelines.data() + 4));
    if (subpixel) {
        HIMALAYA_TRY(make_pipelines(ctx, layout, sub_prefix.c_str(), acc16, "", pipelines.data() + 8));
        HIMALAYA_TRY(make_pipelines(ctx, layout, sub_prefix.c_str(), acc16, "_p", pipelines.data() + 12));
    }
    // Tuning overrides (benchmarks): HIMALAYA_GPU_UNET_ROWS=2|4, HIMALAYA_GPU_UNET_NF=1|2.
    const std::string name = std::string(acc16 ? "coopmat-acc16" : "coopmat") + (emulated ? "-emulated"
                                                                                 : khr    ? "-khr"
                                                                                          : "");
    return std::unique_ptr<UnetConvKernel>(
        std::make_unique<CoopmatConvKernel>(std::move(pipelines), name, env_choice("HIMALAYA_GPU_UNET_ROWS", 2, 4),
                                            env_choice("HIMALAYA_GPU_UNET_NF", 1, 2)));
}

}  // namespace himalaya::denoise

namespace himalaya::denoise {

namespace {

// Whether the device lists a cooperative-matrix shape that `accept`s, through the instance-level
// query `name` (both extensions' queries have the same signature); an error when it is not exported.
template <class Props, class Accept>
Result<bool> has_shape(rhi::Context& ctx, const char* name, VkStructureType type, Accept accept) {
    using List = VkResult(VKAPI_PTR*)(VkPhysicalDevice, uint32_t*, Props*);
    auto list = reinterpret_cast<List>(vkGetInstanceProcAddr(ctx.instance(), name));
    if (!list) return make_error(ErrorCode::kUnsupported, name);
    uint32_t count = 0;
    list(ctx.physical_device(), &count, nullptr);
    Props blank{};
    blank.sType = type;
    std::vector<Props> shapes(count, blank);
    list(ctx.physical_device(), &count, shapes.data());
    return std::any_of(shapes.begin(), shapes.end(), accept);
}

}  // namespace

CoopmatApi coopmat_api(const rhi::Context& ctx) {
    const char* forced = std::getenv("HIMALAYA_GPU_UNET_COOPMAT");
    if (forced && std::string(forced) == "khr") return CoopmatApi::kKhr;
    if (forced && std::string(forced) == "nv") return CoopmatApi::kNv;
    return !ctx.info().features.cooperative_matrix && ctx.info().features.cooperative_matrix_khr ? CoopmatApi::kKhr
                                                                                                 : CoopmatApi::kNv;
}

const char* coopmat_api_name(CoopmatApi api) {
    return api == CoopmatApi::kKhr ? "VK_KHR_cooperative_matrix" : "VK_NV_cooperative_matrix";
}

Status coopmat_support(rhi::Context& ctx, bool acc16) {
    return coopmat_support(ctx, acc16, coopmat_api(ctx));
}

Status coopmat_support(rhi::Context& ctx, bool acc16, CoopmatApi api) {
    auto missing = [](const std::string& what) {
        return make_error(ErrorCode::kUnsupported, "gpu unet: no cooperative-matrix kernel here: " + what);
    };
    const bool khr = api == CoopmatApi::kKhr;
    const bool enabled = khr ? ctx.info().features.cooperative_matrix_khr : ctx.info().features.cooperative_matrix;
    if (!enabled) return missing(std::string(coopmat_api_name(api)) + " is not enabled");
    if (khr && shaders_denoise_gpu::find("unet_conv_ck_r2_n1.comp").empty())
        return missing(
            "this build has no VK_KHR_cooperative_matrix shaders (built without trixie's glslang: "
            "scripts/setup brings it)");
    VkPhysicalDeviceVulkan11Properties props11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_PROPERTIES};
    VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &props11};
    vkGetPhysicalDeviceProperties2(ctx.physical_device(), &props);
    if (props11.subgroupSize != 32)
        return missing("subgroups of " + std::to_string(props11.subgroupSize) + " invocations (the kernel needs 32)");
    constexpr uint32_t kSharedBytes = 18 * 34 * 48 + 9 * 2 * 512;  // the 4-row, 2-block variant
    if (props.properties.limits.maxComputeSharedMemorySize < kSharedBytes)
        return missing(std::to_string(props.properties.limits.maxComputeSharedMemorySize) +
                       " bytes of shared memory (the kernel needs " + std::to_string(kSharedBytes) + ")");
    const char* query =
        khr ? "vkGetPhysicalDeviceCooperativeMatrixPropertiesKHR" : "vkGetPhysicalDeviceCooperativeMatrixPropertiesNV";
    Result<bool> found =
        khr ? has_shape<VkCooperativeMatrixPropertiesKHR>(
                  ctx, query, VK_STRUCTURE_TYPE_COOPERATIVE_MATRIX_PROPERTIES_KHR,
                  [acc16](const VkCooperativeMatrixPropertiesKHR& s) {
                      const VkComponentTypeKHR acc =
                          acc16 ? VK_COMPONENT_TYPE_FLOAT16_KHR : VK_COMPONENT_TYPE_FLOAT32_KHR;
                      return s.MSize == 16 && s.NSize == 16 && s.KSize == 16 &&
                             s.AType == VK_COMPONENT_TYPE_FLOAT16_KHR && s.BType == VK_COMPONENT_TYPE_FLOAT16_KHR &&
                             s.CType == acc && s.ResultType == acc && s.scope == VK_SCOPE_SUBGROUP_KHR;
                  })
            : has_shape<VkCooperativeMatrixPropertiesNV>(
                  ctx, query, VK_STRUCTURE_TYPE_COOPERATIVE_MATRIX_PROPERTIES_NV,
                  [acc16](const VkCooperativeMatrixPropertiesNV& s) {
                      const VkComponentTypeNV acc = acc16 ? VK_COMPONENT_TYPE_FLOAT16_NV : VK_COMPONENT_TYPE_FLOAT32_NV;
                      return s.MSize == 16 && s.NSize == 16 && s.KSize == 16 &&
                             s.AType == VK_COMPONENT_TYPE_FLOAT16_NV && s.BType == VK_COMPONENT_TYPE_FLOAT16_NV &&
                             s.CType == acc && s.DType == acc && s.scope == VK_SCOPE_SUBGROUP_NV;
                  });
    if (!found) return missing(std::string(query) + " is not exported");
    if (!*found)
        return missing(std::string(acc16 ? "no 16x16x16 fp16 x fp16 -> fp16 subgroup shape"
                                         : "no 16x16x16 fp16 x fp16 -> fp32 subgroup shape") +
                       (khr ? " (KHR)" : ""));
    return {};
}

}  // namespace himalaya::denoise
