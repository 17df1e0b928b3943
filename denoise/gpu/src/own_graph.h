#pragma once
// record() of GpuUnet and GpuAtrous (internal): their passes through a render graph of their own.
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/graph/render_graph.h>

#include <string>
#include <utility>
#include <vector>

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

// The request's caller images as graph resources ("<prefix> color", ...); absent albedo/normal give
// an invalid id. The same buffer twice (in place) is one resource, so its read and write stay one
// chain.
struct ImportedImages {
    graph::BufferId color, albedo, normal, output;
};

inline ImportedImages import_images(graph::RenderGraph& graph, const GpuUnetRequest& request,
                                    const std::string& prefix) {
    std::vector<std::pair<VkBuffer, graph::BufferId>> imported;
    auto import = [&](const GpuUnetImage& image, const char* name) {
        if (!image.buffer) return graph::BufferId{};
        for (const auto& [buffer, id] : imported)
            if (buffer == image.buffer) return id;
        const graph::BufferId id = graph.import_buffer(prefix + name, image.buffer, image.size, *image.state);
        imported.emplace_back(image.buffer, id);
        return id;
    };
    ImportedImages ids;
    ids.color = import(request.color, " color");
    ids.albedo = import(request.albedo, " albedo");
    ids.normal = import(request.normal, " normal");
    ids.output = import(request.output, " output");
    return ids;
}

}  // namespace himalaya::denoise
