#pragma once
// Headless tonemapping: runs the real TonemappingPass on a GPU image into an offscreen
// R8G8B8A8_SRGB (or UNORM) target and reads the 8-bit result back (CLI `tonemap`, `render`, tests).
#include <himalaya/passes/tonemapping_pass.h>

#include <cstdint>
#include <vector>

namespace himalaya::passes {

struct OffscreenTonemapParams {
    float exposure = 1.0f;
    uint32_t debug_render_mode = 0;
};

// `source` must have SAMPLED usage; `source_state` is its tracked state. The pass's target format
// decides the offscreen format (R8G8B8A8_SRGB for hardware encoding, R8G8B8A8_UNORM for the
// shader-encoding variant). Returns width*height*4 bytes, row 0 at the top.
[[nodiscard]] Result<std::vector<uint8_t>> tonemap_offscreen(rhi::Context& ctx, graph::FrameResources& resources,
                                                             const TonemappingPass& pass,
                                                             const graph::ImportedImage& source,
                                                             graph::ResourceState& source_state,
                                                             const OffscreenTonemapParams& params);

}  // namespace himalaya::passes
