// Swapchain surface-format choice, without a GPU: HDR only when asked and offered, SDR otherwise.
#include <himalaya/rhi/swapchain.h>

#include <gtest/gtest.h>

using himalaya::rhi::choose_surface_format;
using himalaya::rhi::SwapchainHdr;

TEST(SurfaceFormat, HdrOnlyWhenAskedAndOffered) {
    const VkSurfaceFormatKHR srgb{VK_FORMAT_B8G8R8A8_SRGB, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR};
    const VkSurfaceFormatKHR unorm{VK_FORMAT_B8G8R8A8_UNORM, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR};
    const VkSurfaceFormatKHR hdr10{VK_FORMAT_A2B10G10R10_UNORM_PACK32, VK_COLOR_SPACE_HDR10_ST2084_EXT};
    const VkSurfaceFormatKHR scrgb{VK_FORMAT_R16G16B16A16_SFLOAT, VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT};
    const std::vector<VkSurfaceFormatKHR> all = {unorm, hdr10, scrgb, srgb};
    EXPECT_EQ(choose_surface_format(all, SwapchainHdr::kOff).format, VK_FORMAT_B8G8R8A8_SRGB);
    EXPECT_EQ(choose_surface_format(all, SwapchainHdr::kHdr10).colorSpace, VK_COLOR_SPACE_HDR10_ST2084_EXT);
    EXPECT_EQ(choose_surface_format(all, SwapchainHdr::kScRgb).colorSpace, VK_COLOR_SPACE_EXTENDED_SRGB_LINEAR_EXT);
    EXPECT_EQ(choose_surface_format(all, SwapchainHdr::kAuto).colorSpace, VK_COLOR_SPACE_HDR10_ST2084_EXT);
    EXPECT_EQ(choose_surface_format({unorm, scrgb}, SwapchainHdr::kAuto).format, VK_FORMAT_R16G16B16A16_SFLOAT);
    // What lavapipe offers: SDR only, so every mode falls back to it.
    for (const SwapchainHdr mode : {SwapchainHdr::kAuto, SwapchainHdr::kHdr10, SwapchainHdr::kScRgb}) {
        const VkSurfaceFormatKHR f = choose_surface_format({unorm, srgb}, mode);
        EXPECT_EQ(f.format, VK_FORMAT_B8G8R8A8_SRGB);
        EXPECT_EQ(f.colorSpace, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR);
    }
    // A 10-bit format in another color space is not HDR10.
    const VkSurfaceFormatKHR a2_srgb{VK_FORMAT_A2B10G10R10_UNORM_PACK32, VK_COLOR_SPACE_SRGB_NONLINEAR_KHR};
    EXPECT_EQ(choose_surface_format({a2_srgb, unorm}, SwapchainHdr::kHdr10).format, VK_FORMAT_B8G8R8A8_UNORM);
}
