#pragma once
// What GpuUnet and GpuAtrous share about the caller's images (internal): their checks, formats,
// descriptors and graph resources (buffers or sampled images), and record() through a render
// graph of their own.
#include <himalaya/denoise/gpu/gpu_unet.h>
#include <himalaya/graph/gpu_transfer.h>
#include <himalaya/graph/render_graph.h>
#include <himalaya/rhi/descriptors.h>

#include <string>
#include <utility>
#include <vector>

namespace himalaya::denoise {

// The three descriptor bindings of the sampled-image inputs (colour, albedo, normal) after a
// filter's storage-buffer bindings.
struct InputImageBindings {
    uint32_t color = 0, albedo = 0, normal = 0;
};

// A set layout of `buffers` storage buffers (bindings 0..buffers-1) and the three combined image
// samplers of `images`.
[[nodiscard]] inline Result<rhi::DescriptorSetLayout> make_caller_set_layout(rhi::Context& ctx, uint32_t buffers,
                                                                             const InputImageBindings& images,
                                                                             const char* name) {
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    for (uint32_t b = 0; b < buffers; ++b)
        bindings.push_back({b, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
    for (const uint32_t b : {images.color, images.albedo, images.normal})
        bindings.push_back({b, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr});
    return rhi::DescriptorSetLayout::create(ctx, bindings, name);
}

// The request with every graph_image slot's `image` filled from `graph` (view, format, extent), so
// the checks and descriptor writes below see it. kInvalidArgument for an id `graph` does not hold.
template <class Request>
[[nodiscard]] Result<Request> resolve_graph_images(const graph::RenderGraph& graph, const Request& request,
                                                   const char* who) {
    Request req = request;
    for (GpuUnetImage* image : {&req.color, &req.albedo, &req.normal, &req.output}) {
        if (!image->graph_image.valid()) continue;
        if (!graph.has_image(image->graph_image))
            return make_error(ErrorCode::kInvalidArgument, std::string(who) + ": graph_image is not in this graph");
        image->image = graph.image(image->graph_image);
    }
    return req;
}

[[nodiscard]] inline bool has_image_inputs(const GpuUnetRequest& request) {
    return request.color.is_image() || request.albedo.is_image() || request.normal.is_image();
}

// Checks a (resolved) request's images: colour and output present, the output a buffer, each
// image by check_gpu_image. `who`: "gpu unet".
template <class Request>
[[nodiscard]] Status check_caller_images(rhi::Context& ctx, const Request& request, const char* who) {
    const std::string prefix = std::string(who) + ": ";
    if (request.width == 0 || request.height == 0)
        return make_error(ErrorCode::kInvalidArgument, prefix + "empty image");
    if (!request.color.present() || !request.output.present())
        return make_error(ErrorCode::kInvalidArgument, prefix + "color and output are required");
    if (request.output.is_image())
        return make_error(ErrorCode::kInvalidArgument, prefix + "the output must be a storage buffer, not an image");
    const VkFormat color_format = request.color.image.format;
    if (request.color.is_image() && request.srgb &&
        (color_format == VK_FORMAT_R8G8B8A8_SRGB || color_format == VK_FORMAT_B8G8R8A8_SRGB ||
         color_format == VK_FORMAT_A8B8G8R8_SRGB_PACK32)) {
        return make_error(ErrorCode::kInvalidArgument,
                          prefix + "an *_SRGB color view is read as linear values: leave srgb unset for it");
    }
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(ctx.physical_device(), &props);
    const GpuUnetImage* images[] = {&request.color, &request.albedo, &request.normal, &request.output};
    const char* names[] = {"color", "albedo", "normal", "output"};
    for (size_t i = 0; i < 4; ++i) {
        if (images[i]->present())
            HIMALAYA_TRY(check_gpu_image(*images[i], who, names[i], request.width, request.height,
                                         props.limits.maxStorageBufferRange));
    }
    return {};
}

// Every image's format code, 3 bits each (common/unet.glsl UNET_FORMAT); absent images 0.
[[nodiscard]] inline uint32_t caller_formats(const GpuUnetRequest& request) {
    uint32_t formats = 0;
    const GpuUnetImage* images[] = {&request.color, &request.albedo, &request.normal, &request.output};
    for (uint32_t i = 0; i < 4; ++i) {
        if (images[i]->present()) formats |= images[i]->format() << (3 * i);
    }
    return formats;
}

// What a filter binds where the request has nothing: a 1x1 sampled image (lavapipe reads every
// descriptor of a bound set, so even bindings no pipeline uses must hold a valid one), a sampler,
// and a 16-byte storage buffer for the buffer bindings of inputs that are images. Neither is
// ever written, so the reads synchronization validation attributes to a shader's statically used
// bindings never race anything.
struct InputImageSpares {
    rhi::Image image;
    graph::ResourceState state;
    rhi::Sampler sampler;
    rhi::Buffer buffer;

    [[nodiscard]] Status create(rhi::Context& ctx, const char* name) {
        auto buffer_or =
            rhi::Buffer::create(ctx, {16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, rhi::MemoryUsage::kGpuOnly, name});
        if (!buffer_or) return buffer_or.error();
        buffer = std::move(*buffer_or);
        auto image_or = graph::upload_image(ctx, base::HostImage(1, 1, 4), VK_FORMAT_R16G16B16A16_SFLOAT,
                                            VK_IMAGE_USAGE_SAMPLED_BIT, state, name, graph::Use::kSampledCompute);
        if (!image_or) return image_or.error();
        image = std::move(*image_or);
        auto sampler_or = rhi::Sampler::create_nearest_clamp(ctx);
        if (!sampler_or) return sampler_or.error();
        sampler = std::move(*sampler_or);
        return {};
    }
};

// Writes the inputs' descriptors of `set` (a checked request): each input's buffer binding
// (`buffers`: colour, albedo, normal) and image binding. A slot that is absent or of the other kind
// gets the spare: a pass declares only the inputs it reads, and the spares are never written, so
// the accesses synchronization validation attributes to statically used bindings race nothing.
inline void write_caller_inputs(const rhi::Context& ctx, VkDescriptorSet set, const GpuUnetRequest& request,
                                const uint32_t (&buffers)[3], const InputImageBindings& images,
                                const InputImageSpares& spares) {
    const GpuUnetImage* inputs[] = {&request.color, &request.albedo, &request.normal};
    const uint32_t image_bindings[] = {images.color, images.albedo, images.normal};
    for (size_t i = 0; i < 3; ++i) {
        const bool image = inputs[i]->is_image();
        rhi::write_storage_buffer(ctx, set, buffers[i],
                                  !image && inputs[i]->buffer ? inputs[i]->buffer : spares.buffer.handle());
        rhi::write_combined_image(ctx, set, image_bindings[i], image ? inputs[i]->image.view : spares.image.view(),
                                  spares.sampler.handle(), VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL);
    }
}

// Records add_passes(graph, request) into `cmd` and compiles and executes a graph of its own around
// them (never submits, never waits). Buffers without a state get a fresh local one (the caller
// made them visible and synchronizes later uses), images ready_for(kSampledCompute); an in-place
// output shares the color's. graph_image slots are refused (there is no caller graph).
template <class Request, class AddPasses>
Status record_in_own_graph(rhi::Context* ctx, VkCommandBuffer cmd, const Request& request, AddPasses&& add_passes) {
    Request req = request;
    graph::ResourceState local[4];
    GpuUnetImage* images[] = {&req.color, &req.albedo, &req.normal, &req.output};
    for (size_t i = 0; i < 4; ++i) {
        if (images[i]->graph_image.valid())
            return make_error(ErrorCode::kInvalidArgument, "graph_image is for add_passes; record() takes `image`");
        if (images[i]->is_image()) local[i] = graph::ready_for(graph::Use::kSampledCompute);
        if (images[i]->present() && !images[i]->state) images[i]->state = &local[i];
    }
    if (!request.output.state && req.output.buffer == req.color.buffer) req.output.state = req.color.state;
    graph::RenderGraph graph(ctx);
    HIMALAYA_TRY(add_passes(graph, req));
    HIMALAYA_TRY(graph.compile());
    graph.execute(cmd);
    return {};
}

// One caller image as a graph resource: a buffer or a sampled image (or neither: absent).
struct CallerResource {
    graph::BufferId buffer;
    graph::ImageId image;
    [[nodiscard]] bool valid() const { return buffer.valid() || image.valid(); }
};

// The request's caller images as graph resources ("<prefix> color", ...). The same buffer twice
// (in place) is one resource, so its read and write stay one chain; a graph_image is used as it is.
struct ImportedImages {
    CallerResource color, albedo, normal, output;

    // Declares `pass`'s reads of the inputs (colour only with `color_only`): sampled or storage.
    void use_inputs(graph::PassBuilder& pass, bool color_only = false) const {
        for (const CallerResource* r : {&color, &albedo, &normal}) {
            if (r->image.valid()) pass.use(r->image, graph::Use::kSampledCompute);
            if (r->buffer.valid()) pass.use(r->buffer, graph::Use::kStorageReadCompute);
            if (color_only) break;
        }
    }
};

inline ImportedImages import_images(graph::RenderGraph& graph, const GpuUnetRequest& request,
                                    const std::string& prefix) {
    std::vector<std::pair<VkBuffer, graph::BufferId>> imported;
    auto import = [&](const GpuUnetImage& image, const char* name) {
        CallerResource r;
        if (image.graph_image.valid()) {
            r.image = image.graph_image;
        } else if (image.is_image()) {
            r.image = graph.import_image(prefix + name, image.image, *image.state);
        } else if (image.buffer) {
            for (const auto& [buffer, id] : imported)
                if (buffer == image.buffer) r.buffer = id;
            if (!r.buffer.valid()) {
                r.buffer = graph.import_buffer(prefix + name, image.buffer, image.size, *image.state);
                imported.emplace_back(image.buffer, r.buffer);
            }
        }
        return r;
    };
    ImportedImages ids;
    ids.color = import(request.color, " color");
    ids.albedo = import(request.albedo, " albedo");
    ids.normal = import(request.normal, " normal");
    ids.output = import(request.output, " output");
    return ids;
}

}  // namespace himalaya::denoise
