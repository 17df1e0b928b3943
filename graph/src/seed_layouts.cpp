#include <himalaya/graph/seed_layouts.h>

namespace himalaya::graph {

Result<SeedLayouts> SeedLayouts::create(rhi::Context& ctx) {
    SeedLayouts s;
    const VkShaderStageFlags all =
        VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT;
    const VkDescriptorSetLayoutBinding global{0, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1, all, nullptr};
    auto g = rhi::DescriptorSetLayout::create(ctx, {&global, 1}, "Set 0 GlobalUBO");
    if (!g) return g.error();
    s.global = std::move(*g);

    // Bindless-sized and partially bound with descriptor indexing; a fixed array without it.
    const bool bindless = ctx.info().features.descriptor_indexing;
    s.texture_array_size = bindless ? 1024 : 16;
    const VkDescriptorSetLayoutBinding textures{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, s.texture_array_size,
                                                VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    const VkDescriptorBindingFlags partially_bound = VK_DESCRIPTOR_BINDING_PARTIALLY_BOUND_BIT;
    VkDescriptorSetLayoutBindingFlagsCreateInfo flags{
        VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_BINDING_FLAGS_CREATE_INFO};
    flags.bindingCount = 1;
    flags.pBindingFlags = &partially_bound;
    auto t = rhi::DescriptorSetLayout::create(ctx, {&textures, 1}, "Set 1 textures", bindless ? &flags : nullptr);
    if (!t) return t.error();
    s.textures = std::move(*t);

    std::array<VkDescriptorSetLayoutBinding, kRenderTargetBindingCount> rt{};
    for (uint32_t i = 0; i < kRenderTargetBindingCount; ++i) {
        rt[i] = {i, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1,
                 VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
    }
    auto r = rhi::DescriptorSetLayout::create(ctx, rt, "Set 2 render targets");
    if (!r) return r.error();
    s.render_targets = std::move(*r);
    return s;
}

}  // namespace himalaya::graph
