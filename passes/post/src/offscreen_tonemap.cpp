#include <himalaya/passes/offscreen_tonemap.h>

#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/rhi/commands.h>

#include <cstring>

namespace himalaya::passes {

Result<std::vector<uint8_t>> tonemap_offscreen(rhi::Context& ctx, graph::FrameResources& resources,
                                               const TonemappingPass& pass, const graph::ImportedImage& source,
                                               graph::ResourceState& source_state,
                                               const OffscreenTonemapParams& params) {
    const VkExtent2D extent = source.extent;
    auto target =
        rhi::Image::create(ctx, {extent.width, extent.height, pass.target_format(),
                                 pass.target_usage() | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, "offscreen LDR target"});
    if (!target) return target.error();
    graph::ResourceState target_state;

    graph::GlobalUniforms globals;
    globals.camera_position_and_exposure.w = params.exposure;
    globals.debug_render_mode = params.debug_render_mode;
    globals.screen_size = {float(extent.width), float(extent.height), 1.0f / float(extent.width),
                           1.0f / float(extent.height)};
    const uint32_t slot = 0;  // nothing else is in flight: one_time_submit waits
    resources.update_globals(slot, globals);

    graph::RenderGraph graph(&ctx);
    graph::FrameContext frame;
    resources.fill(frame, slot);
    frame.hdr_color = graph.import_image("hdr source", source, source_state);
    frame.target = graph.import_image("offscreen target", {target->handle(), target->view(), target->format(), extent},
                                      target_state, {false, std::nullopt});
    pass.record(graph, frame);
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));

    auto bytes =
        graph::download_texels(ctx, {target->handle(), target->view(), target->format(), extent}, target_state);
    if (!bytes) return bytes.error();
    std::vector<uint8_t> out(bytes->size());
    std::memcpy(out.data(), bytes->data(), out.size());
    return out;
}

}  // namespace himalaya::passes
