#pragma once
// RAII 2D (or 3D: depth > 1) images with one default view (none for transfer-only usage), and samplers. Move-only;
// destruction deferred through the Context until the GPU is done with them.
#include <himalaya/rhi/context.h>

namespace himalaya::rhi {

struct ImageDesc {
    uint32_t width = 0;
    uint32_t height = 0;
    VkFormat format = VK_FORMAT_R16G16B16A16_SFLOAT;
    VkImageUsageFlags usage = 0;
    const char* name = nullptr;
    uint32_t depth = 1;  // > 1: a 3D image (and view), e.g. a display LUT
};

class Image {
public:
    Image() = default;
    [[nodiscard]] static Result<Image> create(Context& ctx, const ImageDesc& desc);
    ~Image() { reset(); }
    Image(Image&& other) noexcept { *this = std::move(other); }
    Image& operator=(Image&& other) noexcept;
    Image(const Image&) = delete;
    Image& operator=(const Image&) = delete;

    void reset();

    [[nodiscard]] VkImage handle() const { return image_; }
    [[nodiscard]] VkImageView view() const { return view_; }
    [[nodiscard]] VkFormat format() const { return format_; }
    [[nodiscard]] VkExtent2D extent() const { return extent_; }
    [[nodiscard]] uint32_t depth() const { return depth_; }
    [[nodiscard]] VkImageUsageFlags usage() const { return usage_; }
    [[nodiscard]] bool valid() const { return image_ != VK_NULL_HANDLE; }
    [[nodiscard]] VkDeviceSize byte_size() const;

private:
    Context* ctx_ = nullptr;
    VkImage image_ = VK_NULL_HANDLE;
    VkImageView view_ = VK_NULL_HANDLE;
    VmaAllocation allocation_ = VK_NULL_HANDLE;
    VkFormat format_ = VK_FORMAT_UNDEFINED;
    VkExtent2D extent_{};
    uint32_t depth_ = 1;
    VkImageUsageFlags usage_ = 0;
};

// Bytes per texel of the color formats Himalaya uses (0 for others).
[[nodiscard]] uint32_t format_texel_size(VkFormat format);
[[nodiscard]] bool format_is_srgb(VkFormat format);

class Sampler {
public:
    Sampler() = default;
    // Nearest filtering, clamp-to-edge: the 1:1 read the post-processing passes need (linear
    // filtering of RGBA32F is optional in Vulkan).
    [[nodiscard]] static Result<Sampler> create_nearest_clamp(Context& ctx);
    [[nodiscard]] static Result<Sampler> create_linear_repeat(Context& ctx);
    [[nodiscard]] static Result<Sampler> create(Context& ctx, VkFilter filter, VkSamplerAddressMode mode);
    // Separate address modes for u and v (glTF samplers).
    [[nodiscard]] static Result<Sampler> create(Context& ctx, VkFilter filter, VkSamplerAddressMode mode_u,
                                                VkSamplerAddressMode mode_v);
    ~Sampler() { reset(); }
    Sampler(Sampler&& other) noexcept { *this = std::move(other); }
    Sampler& operator=(Sampler&& other) noexcept;
    Sampler(const Sampler&) = delete;
    Sampler& operator=(const Sampler&) = delete;
    void reset();
    [[nodiscard]] VkSampler handle() const { return sampler_; }

private:
    Context* ctx_ = nullptr;
    VkSampler sampler_ = VK_NULL_HANDLE;
};

}  // namespace himalaya::rhi
