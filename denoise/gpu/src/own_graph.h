#pragma once
// record() of GpuUnet and GpuAtrous (internal): their passes through a render graph of their own.
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/graph/render_graph.h>

namespace himalaya::denoise {

// Records add_passes(graph, request) into `cmd` and compiles and executes a graph of its own around
// them (never submits, never waits). Images without a state get a local one (the caller made them
// visible and synchronizes later uses); an in-place output shares the color's.
template <class Request, class AddPasses>
Status record_in_own_graph(rhi::Context* ctx, VkCommandBuffer cmd, const Request& request, AddPasses&& add_passes) {
    Request req = request;
    graph::ResourceState local[4];
    GpuUnetImage* images[] = {&req.color, &req.albedo, &req.normal, &req.output};
    for (size_t i = 0; i < 4; ++i) {
        if (images[i]->buffer && !images[i]->state) images[i]->state = &local[i];
    }
    if (!request.output.state && req.output.buffer == req.color.buffer) req.output.state = req.color.state;
    graph::RenderGraph graph(ctx);
    HIMALAYA_TRY(add_passes(graph, req));
    HIMALAYA_TRY(graph.compile());
    graph.execute(cmd);
    return {};
}

}  // namespace himalaya::denoise
