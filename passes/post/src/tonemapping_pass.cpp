#include <himalaya/passes/tonemapping_pass.h>

#include <himalaya/rhi/image.h>
#include <himalaya/shaders_post.h>

namespace himalaya::passes {

bool tonemapping_needs_shader_srgb(VkFormat target_format) {
    return !rhi::format_is_srgb(target_format);
}

bool tonemapping_target_is_8bit(VkFormat target_format) {
    switch (target_format) {
        case VK_FORMAT_R8G8B8A8_UNORM:
        case VK_FORMAT_R8G8B8A8_SRGB:
        case VK_FORMAT_B8G8R8A8_UNORM:
        case VK_FORMAT_B8G8R8A8_SRGB:
        case VK_FORMAT_A8B8G8R8_UNORM_PACK32:
        case VK_FORMAT_A8B8G8R8_SRGB_PACK32:
            return true;
        default:
            return false;
    }
}

OffscreenTonemapTarget preferred_offscreen_target(const rhi::Context& ctx) {
    VkFormatProperties props;
    vkGetPhysicalDeviceFormatProperties(ctx.physical_device(), VK_FORMAT_R8G8B8A8_UNORM, &props);
    if (props.optimalTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT) {
        return {TonemapPath::kCompute, VK_FORMAT_R8G8B8A8_UNORM};
    }
    return {TonemapPath::kGraphics, VK_FORMAT_R8G8B8A8_SRGB};
}

Result<std::unique_ptr<TonemappingPass>> TonemappingPass::create(rhi::Context& ctx, graph::FrameResources& resources,
                                                                 VkFormat target_format, TonemapPath path,
                                                                 const TonemapSettings& settings) {
    HIMALAYA_TRY(validate(settings));
    std::unique_ptr<TonemappingPass> pass(new TonemappingPass());
    pass->settings_ = settings;
    pass->ctx_ = &ctx;
    pass->resources_ = &resources;
    pass->path_ = path;
    if (path == TonemapPath::kCompute) {
        VkFormatProperties props;
        vkGetPhysicalDeviceFormatProperties(ctx.physical_device(), VK_FORMAT_R8G8B8A8_UNORM, &props);
        if (target_format != VK_FORMAT_R8G8B8A8_UNORM ||
            !(props.optimalTilingFeatures & VK_FORMAT_FEATURE_STORAGE_IMAGE_BIT)) {
            return make_error(ErrorCode::kUnsupported,
                              "the compute tonemapping path needs an R8G8B8A8_UNORM storage target");
        }
        const VkDescriptorSetLayoutBinding binding{0, VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, 1, VK_SHADER_STAGE_COMPUTE_BIT,
                                                   nullptr};
        auto layout = rhi::DescriptorSetLayout::create(ctx, {&binding, 1}, "Tonemapping target");
        if (!layout) return layout.error();
        pass->target_layout_ = std::move(*layout);
        const rhi::DescriptorSetLayout* layouts[] = {&pass->target_layout_};
        auto pool = rhi::DescriptorPool::create(ctx, layouts, ctx.frames_in_flight());
        if (!pool) return pool.error();
        pass->target_pool_ = std::move(*pool);
        for (uint32_t slot = 0; slot < ctx.frames_in_flight(); ++slot) {
            auto s = pass->target_pool_.allocate(pass->target_layout_);
            if (!s) return s.error();
            pass->target_sets_[slot] = *s;
        }
    } else {
        // Own sets for the plain path (record(cmd, ...)), made here so that record() never submits.
        auto direct = graph::FrameResources::create(ctx);
        if (!direct) return direct.error();
        pass->direct_ = std::move(*direct);
    }
    auto pipeline = pass->build(target_format, settings.op);
    if (!pipeline) return pipeline.error();
    pass->pipelines_[size_t(settings.op)] = std::move(*pipeline);
    pass->format_ = target_format;
    return pass;
}

VkImageUsageFlags TonemappingPass::target_usage() const {
    return path_ == TonemapPath::kCompute ? VK_IMAGE_USAGE_STORAGE_BIT : VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
}

Result<rhi::Pipeline> TonemappingPass::build(VkFormat format, TonemapOperator op) {
    ++pipeline_builds_;
    const uint32_t op_value = uint32_t(op);
    if (path_ == TonemapPath::kCompute) {
        rhi::ComputePipelineDesc desc;
        desc.shader.spirv = shaders_post::find("tonemapping.comp");
        desc.shader.constants = {{1, op_value}, {100, resources_->layouts().texture_array_size}};
        const auto layouts = resources_->layouts().handles();
        desc.set_layouts = {layouts[0], layouts[1], layouts[2], target_layout_.handle()};
        desc.push_constants = {{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants)}};
        desc.name = "Tonemapping (compute)";
        return rhi::Pipeline::create_compute(*ctx_, desc);
    }
    rhi::GraphicsPipelineDesc desc;
    desc.vertex.spirv = shaders_post::find("fullscreen.vert");
    desc.fragment.spirv = shaders_post::find("tonemapping.frag");
    desc.fragment.constants = {{0, tonemapping_needs_shader_srgb(format) ? 1u : 0u},
                               {1, op_value},
                               {100, resources_->layouts().texture_array_size}};
    const auto layouts = resources_->layouts().handles();
    desc.set_layouts.assign(layouts.begin(), layouts.end());
    desc.push_constants = {{VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(PushConstants)}};
    desc.color_formats = {format};
    desc.name = "Tonemapping";
    return rhi::Pipeline::create_graphics(*ctx_, desc);
}

Status TonemappingPass::set_settings(const TonemapSettings& settings) {
    HIMALAYA_TRY(validate(settings));
    rhi::Pipeline& slot = pipelines_[size_t(settings.op)];
    if (!slot.valid()) {
        auto pipeline = build(format_, settings.op);
        if (!pipeline) return pipeline.error();
        slot = std::move(*pipeline);
    }
    settings_ = settings;
    return {};
}

TonemappingPass::PushConstants TonemappingPass::push_constants() const {
    PushConstants push;
    push.reinhard_white = settings_.reinhard_white;
    push.agx_look = uint32_t(settings_.agx_look);
    push.dither_amplitude = settings_.dither && tonemapping_target_is_8bit(format_) ? 1.0f / 255.0f : 0.0f;
    push.dither_seed = settings_.dither_seed;
    return push;
}

Status TonemappingPass::set_target_format(VkFormat format) {
    if (format == format_) return {};
    if (path_ == TonemapPath::kCompute) {
        return make_error(ErrorCode::kUnsupported, "the compute tonemapping path writes R8G8B8A8_UNORM only");
    }
    auto pipeline = build(format, settings_.op);
    if (!pipeline) return pipeline.error();
    // The old pipelines are destroyed once the GPU is done with them; the other operators' are
    // rebuilt for the new format when next selected.
    for (rhi::Pipeline& p : pipelines_) p.reset();
    pipelines_[size_t(settings_.op)] = std::move(*pipeline);
    format_ = format;
    return {};
}

void TonemappingPass::draw(VkCommandBuffer cmd, VkPipeline pipeline, VkPipelineLayout layout, const PushConstants& push,
                           VkImageView target, VkExtent2D extent, const std::array<VkDescriptorSet, 3>& sets) {
    VkRenderingAttachmentInfo color{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
    color.imageView = target;
    color.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
    rendering.renderArea = {{0, 0}, extent};
    rendering.layerCount = 1;
    rendering.colorAttachmentCount = 1;
    rendering.pColorAttachments = &color;
    vkCmdBeginRendering(cmd, &rendering);
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, layout, 0, 3, sets.data(), 0, nullptr);
    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_FRAGMENT_BIT, 0, sizeof(PushConstants), &push);
    const VkViewport viewport{0.0f, 0.0f, float(extent.width), float(extent.height), 0.0f, 1.0f};
    const VkRect2D scissor{{0, 0}, extent};
    vkCmdSetViewport(cmd, 0, 1, &viewport);
    vkCmdSetScissor(cmd, 0, 1, &scissor);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    vkCmdEndRendering(cmd);
}

void TonemappingPass::record(graph::RenderGraph& graph, const graph::FrameContext& frame) const {
    resources_->set_render_target(frame.frame_index, graph::kRtHdrColor, graph.image(frame.hdr_color).view);
    const graph::ImportedImage target = graph.image(frame.target);
    const std::array<VkDescriptorSet, 3> sets = {frame.global_set, frame.texture_set, frame.render_target_set};
    if (path_ == TonemapPath::kCompute) {
        const VkDescriptorSet target_set = target_sets_[frame.frame_index];
        if (target_views_[frame.frame_index] != target.view) {
            rhi::write_storage_image(*ctx_, target_set, 0, target.view);
            target_views_[frame.frame_index] = target.view;
        }
        const std::array<VkDescriptorSet, 4> all = {sets[0], sets[1], sets[2], target_set};
        const VkPipeline pipeline = current().handle();
        const VkPipelineLayout layout = current().layout();
        const PushConstants push = push_constants();
        const VkExtent2D extent = target.extent;
        graph.add_pass("Tonemapping")
            .use(frame.hdr_color, graph::Use::kSampledCompute)
            .use(frame.target, graph::Use::kStorageWriteCompute)
            .execute([=](VkCommandBuffer cmd) {
                vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
                vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 4, all.data(), 0, nullptr);
                vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(PushConstants), &push);
                vkCmdDispatch(cmd, (extent.width + 15) / 16, (extent.height + 7) / 8, 1);
            });
        return;
    }
    const VkPipeline pipeline = current().handle();
    const VkPipelineLayout layout = current().layout();
    const PushConstants push = push_constants();
    graph.add_pass("Tonemapping")
        .use(frame.hdr_color, graph::Use::kSampledFragment)
        .use(frame.target, graph::Use::kColorAttachmentWrite)
        .execute([=](VkCommandBuffer cmd) { draw(cmd, pipeline, layout, push, target.view, target.extent, sets); });
}

Status TonemappingPass::record(VkCommandBuffer cmd, VkImageView source, VkImageView target, VkExtent2D extent,
                               const DirectParams& params) {
    if (path_ == TonemapPath::kCompute) {
        return make_error(ErrorCode::kUnsupported,
                          "direct recording uses the graphics path; create the pass with kGraphics");
    }
    if (params.frame_index >= ctx_->frames_in_flight()) {
        return make_error(ErrorCode::kInvalidArgument,
                          "frame_index " + std::to_string(params.frame_index) + " is not a frame-in-flight slot");
    }
    if (!direct_) {
        return make_error(ErrorCode::kInvalidOperation, "the pass was created without its plain-path resources");
    }
    graph::GlobalUniforms globals;
    globals.camera_position_and_exposure.w = params.exposure;
    globals.debug_render_mode = params.debug_render_mode;
    globals.screen_size = {float(extent.width), float(extent.height), 1.0f / float(extent.width),
                           1.0f / float(extent.height)};
    direct_->update_globals(params.frame_index, globals);
    direct_->set_render_target(params.frame_index, graph::kRtHdrColor, source);
    draw(cmd, current().handle(), current().layout(), push_constants(), target, extent,
         direct_->sets(params.frame_index));
    return {};
}

}  // namespace himalaya::passes
