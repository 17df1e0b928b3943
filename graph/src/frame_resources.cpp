#include <himalaya/graph/frame_resources.h>

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>

#include <cstring>

namespace himalaya::graph {

Result<std::unique_ptr<FrameResources>> FrameResources::create(rhi::Context& ctx) {
    std::unique_ptr<FrameResources> fr(new FrameResources());
    fr->ctx_ = &ctx;
    auto layouts = graph::SeedLayouts::create(ctx);
    if (!layouts) return layouts.error();
    fr->layouts_ = std::move(*layouts);
    const rhi::DescriptorSetLayout* all[] = {&fr->layouts_.global, &fr->layouts_.textures,
                                             &fr->layouts_.render_targets};
    auto pool = rhi::DescriptorPool::create(ctx, all, ctx.frames_in_flight());
    if (!pool) return pool.error();
    fr->pool_ = std::move(*pool);
    auto nearest = rhi::Sampler::create_nearest_clamp(ctx);
    if (!nearest) return nearest.error();
    fr->nearest_ = std::move(*nearest);
    auto linear = rhi::Sampler::create_linear_repeat(ctx);
    if (!linear) return linear.error();
    fr->linear_ = std::move(*linear);

    // A 1x1 transparent black texture every unused binding points at, uploaded (and made visible to
    // all shader stages) through the render graph like any other texture.
    ResourceState placeholder_state;
    auto placeholder =
        upload_image(ctx, base::HostImage(1, 1, 4, 0.0f), VK_FORMAT_R8G8B8A8_UNORM, VK_IMAGE_USAGE_SAMPLED_BIT,
                     placeholder_state, "placeholder", Use::kSampledAllShaders);
    if (!placeholder) return placeholder.error();
    fr->placeholder_ = std::move(*placeholder);

    auto textures = fr->pool_.allocate(fr->layouts_.textures);
    if (!textures) return textures.error();
    fr->texture_set_ = *textures;
    for (uint32_t i = 0; i < fr->layouts_.texture_array_size; ++i) {
        rhi::write_combined_image(ctx, fr->texture_set_, 0, fr->placeholder_.view(), fr->linear_.handle(),
                                  VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, i);
    }
    for (uint32_t slot = 0; slot < ctx.frames_in_flight(); ++slot) {
        auto ubo = rhi::Buffer::create(ctx, {sizeof(GlobalUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT,
                                             rhi::MemoryUsage::kCpuToGpu, "GlobalUBO"});
        if (!ubo) return ubo.error();
        fr->globals_[slot] = std::move(*ubo);
        auto g = fr->pool_.allocate(fr->layouts_.global);
        if (!g) return g.error();
        fr->global_sets_[slot] = *g;
        rhi::write_uniform_buffer(ctx, *g, 0, fr->globals_[slot].handle(), 0, sizeof(GlobalUniforms));
        fr->update_globals(slot, GlobalUniforms{});
        auto rt = fr->pool_.allocate(fr->layouts_.render_targets);
        if (!rt) return rt.error();
        fr->rt_sets_[slot] = *rt;
        for (uint32_t b = 0; b < graph::kRenderTargetBindingCount; ++b) {
            fr->set_render_target(slot, b, fr->placeholder_.view());
        }
    }
    fr->rt_writes_ = 0;
    return fr;
}

void FrameResources::update_globals(uint32_t slot, const GlobalUniforms& globals) {
    std::memcpy(globals_[slot].mapped(), &globals, sizeof(GlobalUniforms));
    (void)globals_[slot].flush();
}

void FrameResources::set_render_target(uint32_t slot, uint32_t binding, VkImageView view) {
    if (rt_views_[slot][binding] == view) return;
    rhi::write_combined_image(*ctx_, rt_sets_[slot], binding, view, nearest_.handle(),
                              VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    rt_views_[slot][binding] = view;
    ++rt_writes_;
}

void FrameResources::set_texture(uint32_t index, VkImageView view, VkSampler sampler) {
    rhi::write_combined_image(*ctx_, texture_set_, 0, view, sampler != VK_NULL_HANDLE ? sampler : linear_.handle(),
                              VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, index);
}

Result<VkSampler> FrameResources::material_sampler(const TextureSampling& sampling) {
    const uint32_t key = uint32_t(sampling.filter) | uint32_t(sampling.mode_u) << 4 | uint32_t(sampling.mode_v) << 8;
    if (auto it = material_samplers_.find(key); it != material_samplers_.end()) return it->second.handle();
    auto sampler = rhi::Sampler::create(*ctx_, sampling.filter, sampling.mode_u, sampling.mode_v);
    if (!sampler) return sampler.error();
    return material_samplers_.emplace(key, std::move(*sampler)).first->second.handle();
}

Status FrameResources::adopt_textures(std::vector<rhi::Image> images, uint64_t key,
                                      const std::vector<TextureSampling>& sampling) {
    if (images.size() > layouts_.texture_array_size) {
        return make_error(ErrorCode::kUnsupported, std::to_string(images.size()) + " textures; this device supports " +
                                                       std::to_string(layouts_.texture_array_size));
    }
    if (!sampling.empty() && sampling.size() != images.size()) {
        return make_error(ErrorCode::kInvalidArgument, "adopt_textures: " + std::to_string(sampling.size()) +
                                                           " samplings for " + std::to_string(images.size()) +
                                                           " images");
    }
    std::vector<VkSampler> samplers(images.size(), linear_.handle());
    for (size_t i = 0; i < sampling.size(); ++i) {
        auto sampler = material_sampler(sampling[i]);
        if (!sampler) return sampler.error();
        samplers[i] = *sampler;
    }
    textures_ = std::move(images);  // old images are destroyed once the GPU is done with them
    for (uint32_t i = 0; i < layouts_.texture_array_size; ++i) {
        set_texture(i, i < textures_.size() ? textures_[i].view() : placeholder_.view(),
                    i < textures_.size() ? samplers[i] : linear_.handle());
    }
    textures_key_ = key;
    return {};
}

void FrameResources::fill(FrameContext& frame, uint32_t slot) const {
    frame.frame_index = slot;
    frame.global_set = global_sets_[slot];
    frame.texture_set = texture_set_;
    frame.render_target_set = rt_sets_[slot];
}

}  // namespace himalaya::graph
