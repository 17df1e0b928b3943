#include <himalaya/rhi/image.h>

#include <utility>

namespace himalaya::rhi {

uint32_t format_texel_size(VkFormat format) {
    switch (format) {
        case VK_FORMAT_R8G8B8A8_UNORM:
        case VK_FORMAT_R8G8B8A8_SRGB:
        case VK_FORMAT_B8G8R8A8_UNORM:
        case VK_FORMAT_B8G8R8A8_SRGB:
        case VK_FORMAT_R32_SFLOAT:
        case VK_FORMAT_R32_UINT:
        case VK_FORMAT_D32_SFLOAT:
        case VK_FORMAT_A2B10G10R10_UNORM_PACK32:
            return 4;
        case VK_FORMAT_R16G16B16A16_SFLOAT:
        case VK_FORMAT_R16G16B16A16_UNORM:
            return 8;
        case VK_FORMAT_R32G32B32A32_SFLOAT:
            return 16;
        default:
            return 0;
    }
}

bool format_is_srgb(VkFormat format) {
    return format == VK_FORMAT_R8G8B8A8_SRGB || format == VK_FORMAT_B8G8R8A8_SRGB ||
           format == VK_FORMAT_A8B8G8R8_SRGB_PACK32;
}

Result<Image> Image::create(Context& ctx, const ImageDesc& desc) {
    if (desc.width == 0 || desc.height == 0 || desc.depth == 0) {
        return make_error(ErrorCode::kInvalidArgument, "image size " + std::to_string(desc.width) + "x" +
                                                           std::to_string(desc.height) + "x" +
                                                           std::to_string(desc.depth) + " is empty");
    }
    const bool volume = desc.depth > 1;
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = volume ? VK_IMAGE_TYPE_3D : VK_IMAGE_TYPE_2D;
    info.format = desc.format;
    info.extent = {desc.width, desc.height, desc.depth};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = desc.usage;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    VmaAllocationCreateInfo alloc{};
    alloc.usage = VMA_MEMORY_USAGE_AUTO_PREFER_DEVICE;
    Image img;
    img.ctx_ = &ctx;
    img.format_ = desc.format;
    img.extent_ = {desc.width, desc.height};
    img.depth_ = desc.depth;
    img.usage_ = desc.usage;
    VkResult r = vmaCreateImage(ctx.allocator(), &info, &alloc, &img.image_, &img.allocation_, nullptr);
    if (r != VK_SUCCESS) {
        return vk_error(std::string("creating image '") + (desc.name ? desc.name : "") + "'", r);
    }
    // A view is only valid for usages that read or write through one (transfer-only images get none).
    const VkImageUsageFlags view_usages =
        VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
        VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_INPUT_ATTACHMENT_BIT;
    if ((desc.usage & view_usages) == 0) {
        if (desc.name) ctx.set_name(VK_OBJECT_TYPE_IMAGE, uint64_t(img.image_), desc.name);
        return img;
    }
    const bool depth = desc.format == VK_FORMAT_D32_SFLOAT || desc.format == VK_FORMAT_D24_UNORM_S8_UINT ||
                       desc.format == VK_FORMAT_D16_UNORM;
    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = img.image_;
    view.viewType = volume ? VK_IMAGE_VIEW_TYPE_3D : VK_IMAGE_VIEW_TYPE_2D;
    view.format = desc.format;
    view.subresourceRange = {VkImageAspectFlags(depth ? VK_IMAGE_ASPECT_DEPTH_BIT : VK_IMAGE_ASPECT_COLOR_BIT), 0, 1, 0,
                             1};
    r = vkCreateImageView(ctx.device(), &view, nullptr, &img.view_);
    if (r != VK_SUCCESS) return vk_error("vkCreateImageView", r);
    if (desc.name) {
        ctx.set_name(VK_OBJECT_TYPE_IMAGE, uint64_t(img.image_), desc.name);
        ctx.set_name(VK_OBJECT_TYPE_IMAGE_VIEW, uint64_t(img.view_), desc.name);
        vmaSetAllocationName(ctx.allocator(), img.allocation_, desc.name);
    }
    return img;
}

Image& Image::operator=(Image&& other) noexcept {
    if (this != &other) {
        reset();
        ctx_ = std::exchange(other.ctx_, nullptr);
        image_ = std::exchange(other.image_, VK_NULL_HANDLE);
        view_ = std::exchange(other.view_, VK_NULL_HANDLE);
        allocation_ = std::exchange(other.allocation_, VK_NULL_HANDLE);
        format_ = std::exchange(other.format_, VK_FORMAT_UNDEFINED);
        extent_ = std::exchange(other.extent_, VkExtent2D{});
        depth_ = std::exchange(other.depth_, 1u);
        usage_ = std::exchange(other.usage_, 0);
    }
    return *this;
}

void Image::reset() {
    if (image_ && ctx_) {
        VkDevice device = ctx_->device();
        VmaAllocator allocator = ctx_->allocator();
        VkImage image = image_;
        VkImageView view = view_;
        VmaAllocation allocation = allocation_;
        ctx_->defer_destroy([device, allocator, image, view, allocation] {
            if (view) vkDestroyImageView(device, view, nullptr);
            vmaDestroyImage(allocator, image, allocation);
        });
    }
    image_ = VK_NULL_HANDLE;
    view_ = VK_NULL_HANDLE;
    allocation_ = VK_NULL_HANDLE;
}

VkDeviceSize Image::byte_size() const {
    return VkDeviceSize(extent_.width) * extent_.height * depth_ * format_texel_size(format_);
}

Result<Sampler> Sampler::create(Context& ctx, VkFilter filter, VkSamplerAddressMode mode) {
    return create(ctx, filter, mode, mode);
}

Result<Sampler> Sampler::create(Context& ctx, VkFilter filter, VkSamplerAddressMode mode_u,
                                VkSamplerAddressMode mode_v) {
    VkSamplerCreateInfo info{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
    info.magFilter = filter;
    info.minFilter = filter;
    info.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
    info.addressModeU = mode_u;
    info.addressModeV = mode_v;
    info.addressModeW = mode_u;
    info.maxLod = VK_LOD_CLAMP_NONE;
    Sampler s;
    s.ctx_ = &ctx;
    HIMALAYA_VK(vkCreateSampler(ctx.device(), &info, nullptr, &s.sampler_));
    return s;
}

Result<Sampler> Sampler::create_nearest_clamp(Context& ctx) {
    return create(ctx, VK_FILTER_NEAREST, VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE);
}

Result<Sampler> Sampler::create_linear_repeat(Context& ctx) {
    return create(ctx, VK_FILTER_LINEAR, VK_SAMPLER_ADDRESS_MODE_REPEAT);
}

Sampler& Sampler::operator=(Sampler&& other) noexcept {
    if (this != &other) {
        reset();
        ctx_ = std::exchange(other.ctx_, nullptr);
        sampler_ = std::exchange(other.sampler_, VK_NULL_HANDLE);
    }
    return *this;
}

void Sampler::reset() {
    if (sampler_ && ctx_) {
        VkDevice device = ctx_->device();
        VkSampler sampler = sampler_;
        ctx_->defer_destroy([device, sampler] { vkDestroySampler(device, sampler, nullptr); });
    }
    sampler_ = VK_NULL_HANDLE;
}

}  // namespace himalaya::rhi
