#include <himalaya/graph/gpu_transfer.h>

#include <himalaya/base/half.h>
#include <himalaya/rhi/buffer.h>
#include <himalaya/rhi/commands.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace himalaya::graph {

Result<std::vector<std::byte>> pack_texels(const base::HostImage& image, VkFormat format) {
    const uint32_t size = rhi::format_texel_size(format);
    if (size == 0 || format == VK_FORMAT_R32_SFLOAT || format == VK_FORMAT_D32_SFLOAT) {
        return make_error(ErrorCode::kUnsupported, "pack_texels: unsupported format");
    }
    if (image.channels != 1 && image.channels != 3 && image.channels != 4) {
        return make_error(ErrorCode::kInvalidArgument,
                          "pack_texels: image has " + std::to_string(image.channels) + " channels");
    }
    std::vector<std::byte> out(image.pixel_count() * size);
    for (size_t i = 0; i < image.pixel_count(); ++i) {
        float rgba[4] = {0.0f, 0.0f, 0.0f, 1.0f};
        for (uint32_t c = 0; c < 4; ++c) {
            if (c < 3)
                rgba[c] = image.pixels[i * image.channels + (image.channels == 1 ? 0 : c)];
            else if (image.channels == 4)
                rgba[c] = image.pixels[i * 4 + 3];
        }
        std::byte* dst = out.data() + i * size;
        switch (format) {
            case VK_FORMAT_R32G32B32A32_SFLOAT:
                std::memcpy(dst, rgba, 16);
                break;
            case VK_FORMAT_R16G16B16A16_SFLOAT:
                for (size_t c = 0; c < 4; ++c) {
                    const uint16_t h = base::float_to_half(rgba[c]);
                    std::memcpy(dst + 2 * c, &h, 2);
                }
                break;
            default:
                for (size_t c = 0; c < 4; ++c) {
                    const float v = std::isnan(rgba[c]) ? 0.0f : std::clamp(rgba[c], 0.0f, 1.0f);
                    dst[c] = std::byte(uint8_t(std::lround(v * 255.0f)));
                }
        }
    }
    return out;
}

Result<base::HostImage> unpack_texels(const std::byte* data, uint32_t width, uint32_t height, VkFormat format) {
    const uint32_t size = rhi::format_texel_size(format);
    if (size == 0) return make_error(ErrorCode::kUnsupported, "unpack_texels: unsupported format");
    base::HostImage img(width, height, 4);
    for (size_t i = 0; i < img.pixel_count(); ++i) {
        const std::byte* src = data + i * size;
        for (size_t c = 0; c < 4; ++c) {
            float v;
            if (format == VK_FORMAT_R32G32B32A32_SFLOAT) {
                std::memcpy(&v, src + 4 * c, 4);
            } else if (format == VK_FORMAT_R16G16B16A16_SFLOAT) {
                uint16_t h;
                std::memcpy(&h, src + 2 * c, 2);
                v = base::half_to_float(h);
            } else {
                v = float(uint8_t(src[c])) / 255.0f;
            }
            img.pixels[i * 4 + c] = v;
        }
    }
    return img;
}

Status upload_texels(rhi::Context& ctx, const ImportedImage& image, std::span<const std::byte> texels,
                     ResourceState& state, std::optional<Use> first_use) {
    auto staging = rhi::Buffer::create(
        ctx, {texels.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, rhi::MemoryUsage::kCpuToGpu, "upload staging"});
    if (!staging) return staging.error();
    std::memcpy(staging->mapped(), texels.data(), texels.size());
    HIMALAYA_TRY(staging->flush());
    RenderGraph graph(&ctx);
    ResourceState staging_state;
    const ImageId dst = graph.import_image("upload target", image, state, {false, std::nullopt});
    const BufferId src = graph.import_buffer("upload staging", staging->handle(), texels.size(), staging_state);
    const VkBuffer src_buffer = staging->handle();
    graph.add_pass("host write").use(src, Use::kHostWrite);
    graph.add_pass("upload").use(src, Use::kTransferSrc).use(dst, Use::kTransferDst).execute([&](VkCommandBuffer cmd) {
        VkBufferImageCopy region{};
        region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        region.imageExtent = {image.extent.width, image.extent.height, image.depth};
        vkCmdCopyBufferToImage(cmd, src_buffer, image.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    });
    if (first_use) graph.add_pass("make visible").use(dst, *first_use);
    HIMALAYA_TRY(graph.compile());
    return rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); });
}

Result<rhi::Image> upload_image(rhi::Context& ctx, const base::HostImage& image, VkFormat format,
                                VkImageUsageFlags usage, ResourceState& state, const char* name,
                                std::optional<Use> first_use, uint32_t depth) {
    if (depth == 0 || image.height % depth != 0) {
        return make_error(ErrorCode::kInvalidArgument, std::string("upload_image: ") + std::to_string(image.height) +
                                                           " rows are not " + std::to_string(depth) + " slices");
    }
    auto texels = pack_texels(image, format);
    if (!texels) return texels.error();
    auto gpu = rhi::Image::create(
        ctx, {image.width, image.height / depth, format, usage | VK_IMAGE_USAGE_TRANSFER_DST_BIT, name, depth});
    if (!gpu) return gpu.error();
    state = ResourceState{};
    ImportedImage target{gpu->handle(), gpu->view(), format, gpu->extent()};
    target.depth = depth;
    HIMALAYA_TRY(upload_texels(ctx, target, *texels, state, first_use));
    return std::move(*gpu);
}

Result<rhi::Buffer> upload_buffer(rhi::Context& ctx, std::span<const std::byte> data, VkBufferUsageFlags usage,
                                  Use first_use, ResourceState& state, const char* name) {
    if (data.empty()) return make_error(ErrorCode::kInvalidArgument, std::string("upload_buffer: no data for ") + name);
    auto staging = rhi::Buffer::create(
        ctx, {data.size(), VK_BUFFER_USAGE_TRANSFER_SRC_BIT, rhi::MemoryUsage::kCpuToGpu, "buffer upload staging"});
    if (!staging) return staging.error();
    std::memcpy(staging->mapped(), data.data(), data.size());
    HIMALAYA_TRY(staging->flush());
    auto gpu = rhi::Buffer::create(
        ctx, {data.size(), usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuOnly, name});
    if (!gpu) return gpu.error();
    state = ResourceState{};
    ResourceState staging_state;
    RenderGraph graph(&ctx);
    const BufferId src = graph.import_buffer("staging", staging->handle(), data.size(), staging_state);
    const BufferId dst = graph.import_buffer(name, gpu->handle(), data.size(), state);
    const VkBuffer src_buffer = staging->handle();
    const VkBuffer dst_buffer = gpu->handle();
    const VkDeviceSize size = data.size();
    graph.add_pass("host write").use(src, Use::kHostWrite);
    graph.add_pass("upload").use(src, Use::kTransferSrc).use(dst, Use::kTransferDst).execute([=](VkCommandBuffer cmd) {
        const VkBufferCopy region{0, 0, size};
        vkCmdCopyBuffer(cmd, src_buffer, dst_buffer, 1, &region);
    });
    graph.add_pass("make visible").use(dst, first_use);
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    return std::move(*gpu);
}

Result<std::vector<std::byte>> download_texels(rhi::Context& ctx, const ImportedImage& image, ResourceState& state) {
    const VkDeviceSize bytes =
        VkDeviceSize(image.extent.width) * image.extent.height * rhi::format_texel_size(image.format);
    if (bytes == 0) return make_error(ErrorCode::kUnsupported, "download_texels: unsupported format");
    auto staging = rhi::Buffer::create(
        ctx, {bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, rhi::MemoryUsage::kGpuToCpu, "readback staging"});
    if (!staging) return staging.error();
    RenderGraph graph(&ctx);
    ResourceState staging_state;
    const ImageId src = graph.import_image("readback source", image, state);
    const BufferId dst = graph.import_buffer("readback staging", staging->handle(), bytes, staging_state);
    const VkBuffer dst_buffer = staging->handle();
    graph.add_pass("readback")
        .use(src, Use::kTransferSrc)
        .use(dst, Use::kTransferDst)
        .execute([&](VkCommandBuffer cmd) {
            VkBufferImageCopy region{};
            region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
            region.imageExtent = {image.extent.width, image.extent.height, 1};
            vkCmdCopyImageToBuffer(cmd, image.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, dst_buffer, 1, &region);
        });
    graph.add_pass("host read").use(dst, Use::kHostRead);
    HIMALAYA_TRY(graph.compile());
    HIMALAYA_TRY(rhi::one_time_submit(ctx, [&](VkCommandBuffer cmd) { graph.execute(cmd); }));
    HIMALAYA_TRY(staging->invalidate());
    std::vector<std::byte> out(bytes);
    std::memcpy(out.data(), staging->mapped(), bytes);
    return out;
}

}  // namespace himalaya::graph
