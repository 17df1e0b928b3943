#include <himalaya/rhi/vk_result.h>

namespace himalaya {

const char* vk_result_name(VkResult result) {
    switch (result) {
#define HIMALAYA_CASE(x) \
    case x:              \
        return #x;
        HIMALAYA_CASE(VK_SUCCESS)
        HIMALAYA_CASE(VK_NOT_READY)
        HIMALAYA_CASE(VK_TIMEOUT)
        HIMALAYA_CASE(VK_EVENT_SET)
        HIMALAYA_CASE(VK_EVENT_RESET)
        HIMALAYA_CASE(VK_INCOMPLETE)
        HIMALAYA_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
        HIMALAYA_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        HIMALAYA_CASE(VK_ERROR_INITIALIZATION_FAILED)
        HIMALAYA_CASE(VK_ERROR_DEVICE_LOST)
        HIMALAYA_CASE(VK_ERROR_MEMORY_MAP_FAILED)
        HIMALAYA_CASE(VK_ERROR_LAYER_NOT_PRESENT)
        HIMALAYA_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
        HIMALAYA_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
        HIMALAYA_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
        HIMALAYA_CASE(VK_ERROR_TOO_MANY_OBJECTS)
        HIMALAYA_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
        HIMALAYA_CASE(VK_ERROR_FRAGMENTED_POOL)
        HIMALAYA_CASE(VK_ERROR_UNKNOWN)
        HIMALAYA_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
        HIMALAYA_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
        HIMALAYA_CASE(VK_ERROR_FRAGMENTATION)
        HIMALAYA_CASE(VK_ERROR_SURFACE_LOST_KHR)
        HIMALAYA_CASE(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        HIMALAYA_CASE(VK_SUBOPTIMAL_KHR)
        HIMALAYA_CASE(VK_ERROR_OUT_OF_DATE_KHR)
        HIMALAYA_CASE(VK_ERROR_VALIDATION_FAILED_EXT)
#undef HIMALAYA_CASE
        default:
            return "VK_ERROR_(unrecognised)";
    }
}

Error vk_error(const std::string& what, VkResult result) {
    ErrorCode code = ErrorCode::kVulkanError;
    if (result == VK_ERROR_OUT_OF_HOST_MEMORY || result == VK_ERROR_OUT_OF_DEVICE_MEMORY)
        code = ErrorCode::kOutOfMemory;
    if (result == VK_ERROR_DEVICE_LOST) code = ErrorCode::kDeviceLost;
    return Error{code, what + " failed: " + vk_result_name(result), int32_t(result)};
}

}  // namespace himalaya
