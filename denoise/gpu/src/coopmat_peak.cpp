// The cooperative-matrix throughput probe (coopmat_peak.h): shaders/coopmat_peak.comp per
// extension, accumulator type and chain count, timed with GPU timestamps.
#include <himalaya/denoise/gpu/coopmat_peak.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>
#include <himalaya/rhi/descriptors.h>
#include <himalaya/rhi/pipeline.h>
#include <himalaya/rhi/timestamps.h>
#include <himalaya/shaders_denoise_gpu.h>

#include "unet_conv_kernel.h"

#include <algorithm>
#include <array>
#include <cstring>

namespace himalaya::denoise {
namespace {

struct PeakPush {
    uint32_t iterations;
    uint32_t store;
};

constexpr double kFlopsPerMma = 2.0 * 16 * 16 * 16;
constexpr uint32_t kSubgroups = 4;

}  // namespace

std::vector<std::string> coopmat_builds() {
    std::vector<std::string> builds;
    if (!shaders_denoise_gpu::find("unet_conv_cm_r2_n1.comp").empty())
        builds.emplace_back(coopmat_api_name(CoopmatApi::kNv));
    if (!shaders_denoise_gpu::find("unet_conv_ck_r2_n1.comp").empty())
        builds.emplace_back(coopmat_api_name(CoopmatApi::kKhr));
    return builds;
}

Result<std::vector<CoopmatPeak>> measure_coopmat_peak(rhi::Context& ctx, uint32_t workgroups, uint32_t iterations,
                                                      uint32_t repeats) {
    if (workgroups == 0 || iterations == 0 || repeats == 0)
        return make_error(ErrorCode::kInvalidArgument, "coopmat peak: workgroups, iterations and repeats must be > 0");
    std::vector<CoopmatApi> apis;
    std::string missing;
    for (const CoopmatApi api : {CoopmatApi::kNv, CoopmatApi::kKhr}) {
        const Status st = coopmat_support(ctx, false, api);
        if (st) {
            apis.push_back(api);
        } else {
            const std::string& why = st.error().message;  // "gpu unet: no ... kernel here: <what>"
            const size_t at = why.find("here: ");
            missing += (missing.empty() ? "" : "; ") + (at == std::string::npos ? why : why.substr(at + 6));
        }
    }
    if (apis.empty())
        return make_error(ErrorCode::kUnsupported, "coopmat peak: no cooperative matrices here: " + missing);

    auto set = rhi::StorageBufferSet::create(ctx, 1, "coopmat peak");
    if (!set) return set.error();
    // A and B (32 uvec4 each: small fp16 values), then the words a store would write.
    constexpr uint32_t kWords = (64 + 128) * 4;
    auto data = rhi::Buffer::create(ctx, {VkDeviceSize(kWords) * 4, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                          rhi::MemoryUsage::kCpuToGpu, "coopmat peak data"});
    if (!data) return data.error();
    auto* words = static_cast<uint32_t*>(data->mapped());
    for (uint32_t i = 0; i < kWords; ++i) words[i] = 0x2c002c00u;  // fp16 1/16 twice: no overflow in fp16
    HIMALAYA_TRY(data->flush());
    rhi::write_storage_buffer(ctx, set->set, 0, data->handle());
    auto timer = rhi::GpuTimer::create(ctx, 2 * (repeats + 1));
    if (!timer) return timer.error();

    std::vector<CoopmatPeak> result;
    for (const CoopmatApi api : apis) {
        for (const bool acc16 : {false, true}) {
            if (!coopmat_support(ctx, acc16, api)) continue;
            for (const uint32_t chains : {2u, 8u}) {
                const std::string shader = std::string("coopmat_peak_") + (api == CoopmatApi::kKhr ? "khr" : "nv") +
                                           "_a" + (acc16 ? "1" : "0") + "_c" + std::to_string(chains) + ".comp";
                const std::span<const uint32_t> spirv = shaders_denoise_gpu::find(shader);
                if (spirv.empty()) continue;
                rhi::ComputePipelineDesc desc;
                desc.shader.spirv = spirv;
                desc.set_layouts = {set->layout.handle()};
                desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, uint32_t(sizeof(PeakPush))}};
                desc.name = shader.c_str();
                auto pipeline = rhi::Pipeline::create_compute(ctx, desc);
                if (!pipeline) return pipeline.error();
                const PeakPush push{iterations, 0};
                HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) {
                    timer->begin(cmd);
                    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline->handle());
                    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline->layout(), 0, 1, &set->set, 0,
                                            nullptr);
                    vkCmdPushConstants(cmd, pipeline->layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), &push);
                    for (uint32_t r = 0; r <= repeats; ++r) {  // the first is the warm-up
                        timer->write(cmd, 2 * r, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
                        vkCmdDispatch(cmd, workgroups, 1, 1);
                        timer->write(cmd, 2 * r + 1, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT);
                        // The shader may write the buffer (pc.store): dispatches in order.
                        VkMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
                        barrier.srcStageMask = barrier.dstStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
                        barrier.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
                        barrier.dstAccessMask =
                            VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
                        VkDependencyInfo dep{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
                        dep.memoryBarrierCount = 1;
                        dep.pMemoryBarriers = &barrier;
                        vkCmdPipelineBarrier2(cmd, &dep);
                    }
                }));
                auto ticks = timer->read(2 * (repeats + 1));
                if (!ticks) return ticks.error();
                std::vector<double> ms;
                for (uint32_t r = 1; r <= repeats; ++r)
                    ms.push_back(timer->ticks_to_ms((*ticks)[size_t(2) * r + 1] - (*ticks)[size_t(2) * r]));
                std::sort(ms.begin(), ms.end());
                CoopmatPeak peak;
                peak.api = coopmat_api_name(api);
                peak.acc16 = acc16;
                peak.chains = chains;
                peak.ms = ms[ms.size() / 2];
                const double flops = double(workgroups) * kSubgroups * chains * iterations * kFlopsPerMma;
                peak.tflops = peak.ms > 0.0 ? flops / (peak.ms * 1e-3) * 1e-12 : 0.0;
                result.push_back(std::move(peak));
            }
        }
    }
    return result;
}

}  // namespace himalaya::denoise
