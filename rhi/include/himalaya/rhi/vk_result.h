#pragma once
// Vulkan side of the error values: names of VkResults and the Error of a failed Vulkan call.
#include <himalaya/base/result.h>

#include <vulkan/vulkan.h>

#include <string>

namespace himalaya {

// Text of a VkResult, e.g. "VK_ERROR_OUT_OF_DEVICE_MEMORY".
[[nodiscard]] const char* vk_result_name(VkResult result);

// Error for a failed Vulkan call: "<what> failed: VK_ERROR_...". Out-of-memory results map to
// ErrorCode::kOutOfMemory and VK_ERROR_DEVICE_LOST to kDeviceLost, everything else to kVulkanError.
[[nodiscard]] Error vk_error(const std::string& what, VkResult result);

}  // namespace himalaya

// Returns a Vulkan error from the enclosing function when `call` does not return VK_SUCCESS.
#define HIMALAYA_VK(call)                                                                               \
    do {                                                                                                \
        VkResult himalaya_vk_result_ = (call);                                                          \
        if (himalaya_vk_result_ != VK_SUCCESS) return ::himalaya::vk_error(#call, himalaya_vk_result_); \
    } while (false)
