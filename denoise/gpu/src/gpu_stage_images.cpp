#include <himalaya/denoise/gpu/gpu_stage_images.h>

#include <utility>

namespace himalaya::denoise {

namespace {

constexpr VkDeviceSize kColorTexel = 16;  // RGBA32F, as the accumulation image
constexpr VkDeviceSize kHalfTexel = 8;    // RGBA16F

void copy_image_to_buffer(VkCommandBuffer cmd, VkImage image, VkBuffer buffer, uint32_t width, uint32_t height) {
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {width, height, 1};
    vkCmdCopyImageToBuffer(cmd, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buffer, 1, &region);
}

}  // namespace

GpuStageImages::GpuStageImages(rhi::Context& ctx, std::string name, bool albedo, bool normal)
    : ctx_(&ctx), name_(std::move(name)), used_{true, albedo, normal, true} {
    if (ctx.info().features.timestamps) {
        auto timer = rhi::GpuTimer::create(ctx, 2);
        if (timer) timer_ = std::move(*timer);
    }
}

uint64_t GpuStageImages::bytes() const {
    uint64_t bytes = 0;
    for (const rhi::Buffer& b : images_) bytes += b.valid() ? b.size() : 0;
    return bytes;
}

Status GpuStageImages::ensure_buffers(uint32_t width, uint32_t height, bool sampled) {
    if (width == width_ && height == height_ && sampled == sampled_ && images_[3].valid()) return {};
    const VkDeviceSize pixels = VkDeviceSize(width) * height;
    const char* names[4] = {" color", " albedo", " normal", " result"};
    for (uint32_t i = 0; i < 4; ++i) {
        images_[i] = {};  // deferred destruction of the old extent's buffer
        states_[i] = {};
        if (!used_[i] || (sampled && i < 3)) continue;
        const VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                         (i == 3 ? VK_BUFFER_USAGE_TRANSFER_SRC_BIT : VK_BUFFER_USAGE_TRANSFER_DST_BIT);
        auto buffer = rhi::Buffer::create(*ctx_, {pixels * (i == 0 ? kColorTexel : kHalfTexel), usage,
                                                  rhi::MemoryUsage::kGpuOnly, (name_ + names[i]).c_str()});
        if (!buffer) return buffer.error();
        images_[i] = std::move(*buffer);
    }
    width_ = width;
    height_ = height;
    sampled_ = sampled;
    has_result_ = false;
    return {};
}

Result<GpuUnetRequest> GpuStageImages::add_inputs(graph::RenderGraph& graph, const GpuDenoiseInputs& inputs) {
    const graph::ImportedImage& beauty = graph.image(inputs.beauty);
    const graph::ImportedImage& albedo = graph.image(inputs.albedo);
    const graph::ImportedImage& normal = graph.image(inputs.normal);
    if (beauty.format != VK_FORMAT_R32G32B32A32_SFLOAT || albedo.format != VK_FORMAT_R16G16B16A16_SFLOAT ||
        normal.format != VK_FORMAT_R16G16B16A16_SFLOAT) {
        return make_error(ErrorCode::kInvalidArgument,
                          "the GPU denoiser takes an R32G32B32A32_SFLOAT beauty and R16G16B16A16_SFLOAT albedo and "
                          "normal images");
    }
    for (const graph::ImportedImage* image : {&beauty, &albedo, &normal}) {
        if (image->extent.width != inputs.width || image->extent.height != inputs.height) {
            return make_error(ErrorCode::kInvalidArgument, "the GPU denoiser's images must all be " +
                                                               std::to_string(inputs.width) + "x" +
                                                               std::to_string(inputs.height));
        }
    }
    bool sampled = true;
    const graph::ImportedImage* used_images[3] = {&beauty, &albedo, &normal};
    for (uint32_t i = 0; i < 3; ++i) {
        if (used_[i] && (!used_images[i]->view || !(used_images[i]->usage & VK_IMAGE_USAGE_SAMPLED_BIT)))
            sampled = false;
    }
    HIMALAYA_TRY(ensure_buffers(inputs.width, inputs.height, sampled));
    graph::BufferId ids[4];
    for (uint32_t i = 0; i < 4; ++i) {
        if (images_[i].valid())
            ids[i] = graph.import_buffer(name_ + " image", images_[i].handle(), images_[i].size(), states_[i]);
    }
    if (timer_) {
        graph.add_pass(name_ + " timestamp begin").execute([timer = &*timer_](VkCommandBuffer cmd) {
            timer->begin(cmd);
            timer->write(cmd, 0);
        });
    }
    GpuUnetRequest req;
    if (sampled) {
        req.color.graph_image = inputs.beauty;
        if (used_[1]) req.albedo.graph_image = inputs.albedo;
        if (used_[2]) req.normal.graph_image = inputs.normal;
    } else {
        graph::PassBuilder pass = graph.add_pass(name_ + " inputs");
        const graph::ImageId sources[3] = {inputs.beauty, inputs.albedo, inputs.normal};
        VkImage images[3] = {beauty.image, albedo.image, normal.image};
        VkBuffer buffers[3] = {};
        for (uint32_t i = 0; i < 3; ++i) {
            if (!images_[i].valid()) continue;
            pass.use(sources[i], graph::Use::kTransferSrc).use(ids[i], graph::Use::kTransferDst);
            buffers[i] = images_[i].handle();
        }
        pass.execute([w = inputs.width, h = inputs.height, i0 = images[0], i1 = images[1], i2 = images[2],
                      b0 = buffers[0], b1 = buffers[1], b2 = buffers[2]](VkCommandBuffer cmd) {
            copy_image_to_buffer(cmd, i0, b0, w, h);
            if (b1) copy_image_to_buffer(cmd, i1, b1, w, h);
            if (b2) copy_image_to_buffer(cmd, i2, b2, w, h);
        });
        req.color = {images_[0].handle(), images_[0].size(), 0, 0, &states_[0], false};
        if (images_[1].valid()) req.albedo = {images_[1].handle(), images_[1].size(), 0, 0, &states_[1], true};
        if (images_[2].valid()) req.normal = {images_[2].handle(), images_[2].size(), 0, 0, &states_[2], true};
    }
    req.output = {images_[3].handle(), images_[3].size(), 0, 0, &states_[3], true};
    req.width = inputs.width;
    req.height = inputs.height;
    req.hdr = true;
    return req;
}

void GpuStageImages::add_end(graph::RenderGraph& graph) {
    if (timer_) {
        graph.add_pass(name_ + " timestamp end").execute([timer = &*timer_](VkCommandBuffer cmd) {
            timer->write(cmd, 1);
        });
    }
    has_result_ = true;
}

Status GpuStageImages::add_copy_result(graph::RenderGraph& graph, graph::ImageId denoised) {
    if (!has_result_) return make_error(ErrorCode::kInvalidOperation, name_ + ": no result to copy yet");
    const graph::ImportedImage& image = graph.image(denoised);
    if (image.format != VK_FORMAT_R16G16B16A16_SFLOAT || image.extent.width != width_ ||
        image.extent.height != height_) {
        return make_error(ErrorCode::kInvalidArgument, name_ + ": the denoised image must be R16G16B16A16_SFLOAT and " +
                                                           std::to_string(width_) + "x" + std::to_string(height_));
    }
    const graph::BufferId result =
        graph.import_buffer(name_ + " result", images_[3].handle(), images_[3].size(), states_[3]);
    graph.add_pass(name_ + " copy result")
        .use(result, graph::Use::kTransferSrc)
        .use(denoised, graph::Use::kTransferDst)
        .execute([w = width_, h = height_, src = images_[3].handle(), dst = image.image](VkCommandBuffer cmd) {
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {w, h, 1};
            vkCmdCopyBufferToImage(cmd, src, dst, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
        });
    return {};
}

double GpuStageImages::last_gpu_ms() {
    if (!timer_) return 0.0;
    auto ticks = timer_->read(2);
    if (!ticks || (*ticks)[1] < (*ticks)[0]) return 0.0;
    return timer_->ticks_to_ms((*ticks)[1] - (*ticks)[0]);
}

}  // namespace himalaya::denoise
