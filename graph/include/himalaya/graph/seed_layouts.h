#pragma once
// The seed's descriptor-set model (ARCHITECTURE.md §4.4): Set 0 GlobalUBO, Set 1 the material
// texture array, Set 2 the render targets (bindings.glsl).
#include <himalaya/rhi/descriptors.h>

#include <array>

namespace himalaya::graph {

// Binding numbers of Set 2 (bindings.glsl).
enum RenderTargetBinding : uint32_t {
    kRtHdrColor = 0,
    kRtDepthResolved = 1,
    kRtNormalResolved = 2,
    kRtAoTexture = 3,
    kRtContactShadowMask = 4,
    kRenderTargetBindingCount = 5,
};

// The seed's set layouts. Set 1 is a fixed-size array where descriptor indexing is missing
// (lavapipe), else a larger partially-bound array. Every binding of Set 2 is written at creation
// with a 1x1 placeholder so sets are always complete.
struct SeedLayouts {
    rhi::DescriptorSetLayout global;          // Set 0: binding 0 GlobalUBO
    rhi::DescriptorSetLayout textures;        // Set 1: binding 0 sampler2D textures[texture_array_size]
    rhi::DescriptorSetLayout render_targets;  // Set 2: bindings 0..4 sampler2D
    uint32_t texture_array_size = 16;

    [[nodiscard]] static Result<SeedLayouts> create(rhi::Context& ctx);
    [[nodiscard]] std::array<VkDescriptorSetLayout, 3> handles() const {
        return {global.handle(), textures.handle(), render_targets.handle()};
    }
};

}  // namespace himalaya::graph
