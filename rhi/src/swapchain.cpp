#include <himalaya/rhi/swapchain.h>

#include <algorithm>
#include <utility>

namespace himalaya::rhi {

namespace {

bool is_srgb_format(VkFormat format) {
    return format == VK_FORMAT_B8G8R8A8_SRGB || format == VK_FORMAT_R8G8B8A8_SRGB ||
           format == VK_FORMAT_A8B8G8R8_SRGB_PACK32;
}

VkSurfaceFormatKHR choose_sdr_format(const std::vector<VkSurfaceFormatKHR>& formats) {
    const VkFormat preferred[] = {VK_FORMAT_B8G8R8A8_SRGB, VK_FORMAT_R8G8B8A8_SRGB, VK_FORMAT_B8G8R8A8_UNORM,
                                  VK_FORMAT_R8G8B8A8_UNORM};
    for (VkFormat want : preferred) {
        for (const auto& f : formats) {
            if (f.format == want && f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) return f;
        }
    }
    return formats.front();
}

}  // namespace

VkSurfaceFormatKHR choose_surface_format(const std::vector<VkSurfaceFormatKHR>& formats, SwapchainHdr hdr) {
    const auto find = [&](VkColorSpaceKHR space, std::initializer_list<VkFormat> wanted) -> const VkSurfaceFormatKHR* {
        for (VkFormat w : wanted) {
            for (const auto& f : formats) {
                if (f.colorSpace == space && f.format == w) return &f;
            }
        }
        return nullptr;
    };
    const VkSurfaceFormatKHR* hdr10 =
        find(VK_COLOR_SPACE_HDR10_ST2084_EXT, {VK_FORMAT_A2B10G10R10_UNORM_PACK32, VK_FORMAT_R16G16B16A16_UNORM});
    const VkSurfaceFormatKHR* scrgb = find(VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT, {VK_FORMAT_R16G16B16A16_SFLOAT});
    if ((hdr == SwapchainHdr::kHdr10 || hdr == SwapchainHdr::kAuto) && hdr10) return *hdr10;
    if ((hdr == SwapchainHdr::kScRgb || hdr == SwapchainHdr::kAuto) && scrgb) return *scrgb;
    return choose_sdr_format(formats);
}

const char* present_mode_name(VkPresentModeKHR mode) {
    switch (mode) {
        case VK_PRESENT_MODE_FIFO_KHR:
            return "fifo";
        case VK_PRESENT_MODE_FIFO_RELAXED_KHR:
            return "fifo-relaxed";
        case VK_PRESENT_MODE_MAILBOX_KHR:
            return "mailbox";
        case VK_PRESENT_MODE_IMMEDIATE_KHR:
            return "immediate";
        default:
            return "other";
    }
}

Result<std::unique_ptr<Swapchain>> Swapchain::create(Context& ctx, const SwapchainOptions& options) {
    if (options.surface == VK_NULL_HANDLE) return make_error(ErrorCode::kInvalidArgument, "Swapchain: no surface");
    VkBool32 supported = VK_FALSE;
    HIMALAYA_VK(
        vkGetPhysicalDeviceSurfaceSupportKHR(ctx.physical_device(), ctx.queue_family(), options.surface, &supported));
    if (!supported) {
        return make_error(ErrorCode::kUnsupported, "device '" + ctx.info().name +
                                                       "' cannot present to this window (pick another with --device)");
    }
    std::unique_ptr<Swapchain> s(new Swapchain());
    s->ctx_ = &ctx;
    s->surface_ = options.surface;
    s->extra_usage_ = options.extra_usage;

    uint32_t count = 0;
    HIMALAYA_VK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physical_device(), options.surface, &count, nullptr));
    std::vector<VkSurfaceFormatKHR> formats(count);
    HIMALAYA_VK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physical_device(), options.surface, &count, formats.data()));
    if (formats.empty()) return make_error(ErrorCode::kUnsupported, "the window surface reports no formats");
    const VkSurfaceFormatKHR chosen = choose_surface_format(formats, options.hdr);
    s->format_ = chosen.format;
    s->color_space_ = chosen.colorSpace;

    HIMALAYA_VK(vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physical_device(), options.surface, &count, nullptr));
    s->modes_.resize(count);
    HIMALAYA_VK(
        vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physical_device(), options.surface, &count, s->modes_.data()));

    VkSemaphoreCreateInfo sem_info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    for (uint32_t i = 0; i < ctx.frames_in_flight(); ++i) {
        VkSemaphore& sem = s->acquire_semaphores_[i];
        HIMALAYA_VK(vkCreateSemaphore(ctx.device(), &sem_info, nullptr, &sem));
        ctx.set_name(VK_OBJECT_TYPE_SEMAPHORE, uint64_t(sem), "swapchain acquire");
    }
    HIMALAYA_TRY(s->build(options.extent, options.present_mode));
    return s;
}

Swapchain::~Swapchain() {
    if (!ctx_) return;
    (void)ctx_->wait_idle();
    destroy_images();
    if (swapchain_) vkDestroySwapchainKHR(ctx_->device(), swapchain_, nullptr);
    for (VkSemaphore sem : acquire_semaphores_) {
        if (sem) vkDestroySemaphore(ctx_->device(), sem, nullptr);
    }
}

bool Swapchain::supports(VkPresentModeKHR mode) const {
    return std::find(modes_.begin(), modes_.end(), mode) != modes_.end();
}

bool Swapchain::needs_shader_srgb() const {
    return !is_srgb_format(format_);
}

void Swapchain::destroy_images() {
    VkDevice device = ctx_->device();
    for (VkImageView view : views_) vkDestroyImageView(device, view, nullptr);
    for (VkSemaphore sem : present_semaphores_) vkDestroySemaphore(device, sem, nullptr);
    views_.clear();
    present_semaphores_.clear();
    images_.clear();
}

Result<VkExtent2D> Swapchain::surface_extent() const {
    VkSurfaceCapabilitiesKHR caps{};
    HIMALAYA_VK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(ctx_->physical_device(), surface_, &caps));
    return caps.currentExtent;
}

Status Swapchain::recreate(VkExtent2D extent, VkPresentModeKHR present_mode) {
    HIMALAYA_TRY(ctx_->wait_idle());
    return build(extent, present_mode);
}

Status Swapchain::build(VkExtent2D extent, VkPresentModeKHR present_mode) {
    VkSurfaceCapabilitiesKHR caps{};
    HIMALAYA_VK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(ctx_->physical_device(), surface_, &caps));
    if (caps.currentExtent.width != UINT32_MAX) {
        extent = caps.currentExtent;
    } else {
        extent.width = std::clamp(extent.width, caps.minImageExtent.width, caps.maxImageExtent.width);
        extent.height = std::clamp(extent.height, caps.minImageExtent.height, caps.maxImageExtent.height);
    }
    if (extent.width == 0 || extent.height == 0) {
        return make_error(ErrorCode::kInvalidArgument, "Swapchain: the window has no area (minimized)");
    }
    uint32_t image_count = std::max(caps.minImageCount + 1, ctx_->frames_in_flight());
    if (caps.maxImageCount != 0) image_count = std::min(image_count, caps.maxImageCount);
    const VkImageUsageFlags usage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | (extra_usage_ & caps.supportedUsageFlags);

    VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
    info.surface = surface_;
    info.minImageCount = image_count;
    info.imageFormat = format_;
    info.imageColorSpace = color_space_;
    info.imageExtent = extent;
    info.imageArrayLayers = 1;
    info.imageUsage = usage;
    info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.preTransform = (caps.supportedTransforms & VK_SURFACE_TRANSFORM_IDENTITY_BIT_KHR) != 0
                            ? VK_SURFACE_TRANSFORM_IDENTITY_BIT_KHR
                            : caps.currentTransform;
    const VkCompositeAlphaFlagBitsKHR alphas[] = {VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR, VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR,
                                                  VK_COMPOSITE_ALPHA_PRE_MULTIPLIED_BIT_KHR,
                                                  VK_COMPOSITE_ALPHA_POST_MULTIPLIED_BIT_KHR};
    info.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
    for (auto alpha : alphas) {
        if (caps.supportedCompositeAlpha & alpha) {
            info.compositeAlpha = alpha;
            break;
        }
    }
    info.presentMode = supports(present_mode) ? present_mode : VK_PRESENT_MODE_FIFO_KHR;
    info.clipped = VK_TRUE;
    info.oldSwapchain = swapchain_;

    VkSwapchainKHR created = VK_NULL_HANDLE;
    HIMALAYA_VK(vkCreateSwapchainKHR(ctx_->device(), &info, nullptr, &created));
    destroy_images();
    if (swapchain_) vkDestroySwapchainKHR(ctx_->device(), swapchain_, nullptr);
    swapchain_ = created;
    extent_ = extent;
    present_mode_ = info.presentMode;
    usage_ = usage;

    uint32_t count = 0;
    HIMALAYA_VK(vkGetSwapchainImagesKHR(ctx_->device(), swapchain_, &count, nullptr));
    images_.resize(count);
    HIMALAYA_VK(vkGetSwapchainImagesKHR(ctx_->device(), swapchain_, &count, images_.data()));
    VkSemaphoreCreateInfo sem_info{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    for (VkImage image : images_) {
        VkImageViewCreateInfo view_info{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        view_info.image = image;
        view_info.viewType = VK_IMAGE_VIEW_TYPE_2D;
        view_info.format = format_;
        view_info.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkImageView view = VK_NULL_HANDLE;
        HIMALAYA_VK(vkCreateImageView(ctx_->device(), &view_info, nullptr, &view));
        views_.push_back(view);
        VkSemaphore sem = VK_NULL_HANDLE;
        HIMALAYA_VK(vkCreateSemaphore(ctx_->device(), &sem_info, nullptr, &sem));
        present_semaphores_.push_back(sem);
        ctx_->set_name(VK_OBJECT_TYPE_IMAGE, uint64_t(image), "swapchain image");
        ctx_->set_name(VK_OBJECT_TYPE_SEMAPHORE, uint64_t(sem), "swapchain present");
    }
    return {};
}

Result<std::optional<AcquiredImage>> Swapchain::acquire(uint32_t slot) {
    VkSemaphore acquired = acquire_semaphores_.at(slot % ctx_->frames_in_flight());
    uint32_t index = 0;
    const VkResult r = vkAcquireNextImageKHR(ctx_->device(), swapchain_, UINT64_MAX, acquired, VK_NULL_HANDLE, &index);
    if (r == VK_ERROR_OUT_OF_DATE_KHR) return std::optional<AcquiredImage>{};
    // SUBOPTIMAL still signals the semaphore: render this frame, present() then asks for a rebuild.
    if (r != VK_SUCCESS && r != VK_SUBOPTIMAL_KHR) return vk_error("vkAcquireNextImageKHR", r);
    return std::optional<AcquiredImage>{
        AcquiredImage{index, images_[index], views_[index], acquired, present_semaphores_[index]}};
}

Result<bool> Swapchain::present(const AcquiredImage& image) {
    VkPresentInfoKHR info{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
    info.waitSemaphoreCount = 1;
    info.pWaitSemaphores = &image.present;
    info.swapchainCount = 1;
    info.pSwapchains = &swapchain_;
    info.pImageIndices = &image.index;
    const VkResult r = vkQueuePresentKHR(ctx_->queue(), &info);
    if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR) return false;
    if (r != VK_SUCCESS) return vk_error("vkQueuePresentKHR", r);
    return true;
}

}  // namespace himalaya::rhi
