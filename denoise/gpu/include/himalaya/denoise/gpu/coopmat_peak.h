#pragma once
// The cooperative-matrix throughput probe (docs/gpu-unet.md, "Speed"): what the device's tensor
// cores give through each Vulkan extension the fast path can use, on registers only — the ceiling
// the GPU UNet's convolutions are measured against (`himalaya bench denoise --coopmat-peak`).
#include <himalaya/base/result.h>
#include <himalaya/rhi/context.h>

#include <string>
#include <vector>

namespace himalaya::denoise {

struct CoopmatPeak {
    std::string api;      // "VK_NV_cooperative_matrix" or "VK_KHR_cooperative_matrix"
    bool acc16 = false;   // fp16 accumulators (else fp32)
    uint32_t chains = 0;  // independent multiply-add chains per subgroup
    double ms = 0.0;      // median GPU time of the dispatch
    double tflops = 0.0;  // 16x16x16 multiply-adds x 8192 FLOP / ms
};

// The cooperative-matrix extensions this build has the fast path's shaders for:
// "VK_NV_cooperative_matrix" (glslc) and, where scripts/setup brought trixie's glslang,
// "VK_KHR_cooperative_matrix".
[[nodiscard]] std::vector<std::string> coopmat_builds();

// Times shaders/coopmat_peak.comp for every extension enabled on `ctx` whose shaders this build
// has, fp32 and fp16 accumulators, 2 and 8 chains (a dispatch of `workgroups` x 4 subgroups,
// `iterations` steps each; median of `repeats` after one warm-up). kUnsupported when no
// cooperative-matrix extension is enabled (the error names what is missing).
[[nodiscard]] Result<std::vector<CoopmatPeak>> measure_coopmat_peak(rhi::Context& ctx, uint32_t workgroups = 2048,
                                                                    uint32_t iterations = 1024, uint32_t repeats = 5);

}  // namespace himalaya::denoise
