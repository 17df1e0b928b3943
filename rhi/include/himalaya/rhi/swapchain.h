#pragma once
// A swapchain on a VkSurfaceKHR created and owned by the caller (rhi knows no window system).
// Semaphores follow the presentation rules of the spec: one acquire semaphore per frame in flight
// (reused only after that frame's submission completed) and one present semaphore per swapchain
// image (a present's wait may outlive every fence we can observe, so it belongs to the image).
//
// Threading: render thread only; present() uses the Context's queue, which nothing else may use at
// the same time (the Denoiser's worker never touches the queue).
#include <himalaya/rhi/commands.h>

#include <optional>
#include <vector>

namespace himalaya::rhi {

// HDR presentation. kAuto takes HDR10 (A2B10G10R10 + VK_COLOR_SPACE_HDR10_ST2084_EXT), else scRGB
// (R16G16B16A16_SFLOAT + VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT); any mode falls back to the SDR
// choice when the surface does not offer it (VK_EXT_swapchain_colorspace, which Context enables
// when present, is what makes surfaces list these color spaces).
enum class SwapchainHdr { kOff, kScRgb, kHdr10, kAuto };

// The surface format a swapchain takes: HDR as asked and offered, else sRGB 8-bit formats first,
// then their UNORM twins (the shader then encodes sRGB), then the first one listed.
[[nodiscard]] VkSurfaceFormatKHR choose_surface_format(const std::vector<VkSurfaceFormatKHR>& formats,
                                                       SwapchainHdr hdr);

struct SwapchainOptions {
    VkSurfaceKHR surface = VK_NULL_HANDLE;  // not destroyed by the Swapchain
    VkExtent2D extent{};                    // wanted size; the surface's current extent wins when it has one
    VkPresentModeKHR present_mode = VK_PRESENT_MODE_FIFO_KHR;  // falls back to FIFO when unsupported
    // Usage of the images besides COLOR_ATTACHMENT (TRANSFER_SRC is added only when supported).
    VkImageUsageFlags extra_usage = 0;
    SwapchainHdr hdr = SwapchainHdr::kOff;
};

// One image acquired for this frame.
struct AcquiredImage {
    uint32_t index = 0;
    VkImage image = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkSemaphore acquired = VK_NULL_HANDLE;  // wait on it at COLOR_ATTACHMENT_OUTPUT
    VkSemaphore present = VK_NULL_HANDLE;   // signal it in the frame's submission; present() waits on it
};

class Swapchain {
public:
    // Fails when the queue of `ctx` cannot present to the surface or the surface has no usable format.
    [[nodiscard]] static Result<std::unique_ptr<Swapchain>> create(Context& ctx, const SwapchainOptions& options);
    ~Swapchain();
    Swapchain(const Swapchain&) = delete;
    Swapchain& operator=(const Swapchain&) = delete;

    // The surface's current extent; {UINT32_MAX, UINT32_MAX} when the swapchain decides, {0, 0}
    // while the window is minimized (recreate() then fails: wait instead).
    [[nodiscard]] Result<VkExtent2D> surface_extent() const;
    // Rebuilds the swapchain for a new size and/or present mode; waits for the device first.
    [[nodiscard]] Status recreate(VkExtent2D extent, VkPresentModeKHR present_mode);

    // Acquires the next image for frame-in-flight `slot`, whose previous submission must have
    // completed. An empty optional means the swapchain is out of date: recreate() and try again.
    [[nodiscard]] Result<std::optional<AcquiredImage>> acquire(uint32_t slot);
    // Presents `image` (its present semaphore waited). Returns false when the swapchain should be
    // recreated (out of date or suboptimal).
    [[nodiscard]] Result<bool> present(const AcquiredImage& image);

    [[nodiscard]] VkFormat format() const { return format_; }
    [[nodiscard]] VkColorSpaceKHR color_space() const { return color_space_; }
    [[nodiscard]] VkExtent2D extent() const { return extent_; }
    [[nodiscard]] VkPresentModeKHR present_mode() const { return present_mode_; }
    [[nodiscard]] VkImageUsageFlags usage() const { return usage_; }
    [[nodiscard]] uint32_t image_count() const { return uint32_t(images_.size()); }
    [[nodiscard]] VkImageView view(uint32_t index) const { return views_.at(index); }
    [[nodiscard]] bool supports(VkPresentModeKHR mode) const;
    // True when the surface had no sRGB format: the renderer must encode sRGB in its shader.
    [[nodiscard]] bool needs_shader_srgb() const;

private:
    Swapchain() = default;
    [[nodiscard]] Status build(VkExtent2D extent, VkPresentModeKHR present_mode);
    void destroy_images();

    Context* ctx_ = nullptr;
    VkSurfaceKHR surface_ = VK_NULL_HANDLE;
    VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
    VkFormat format_ = VK_FORMAT_UNDEFINED;
    VkColorSpaceKHR color_space_ = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
    VkExtent2D extent_{};
    VkPresentModeKHR present_mode_ = VK_PRESENT_MODE_FIFO_KHR;
    VkImageUsageFlags extra_usage_ = 0;
    VkImageUsageFlags usage_ = 0;
    std::vector<VkPresentModeKHR> modes_;
    std::vector<VkImage> images_;
    std::vector<VkImageView> views_;
    std::vector<VkSemaphore> present_semaphores_;                       // one per image
    std::array<VkSemaphore, kMaxFramesInFlight> acquire_semaphores_{};  // one per frame in flight
};

[[nodiscard]] const char* present_mode_name(VkPresentModeKHR mode);

}  // namespace himalaya::rhi
