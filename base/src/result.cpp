#include <himalaya/base/result.h>

#include <new>
#include <stdexcept>

namespace himalaya {

const char* error_code_name(ErrorCode code) {
    switch (code) {
        case ErrorCode::kInvalidArgument:
            return "invalid argument";
        case ErrorCode::kNotFound:
            return "not found";
        case ErrorCode::kIoError:
            return "I/O error";
        case ErrorCode::kFormatError:
            return "format error";
        case ErrorCode::kUnsupported:
            return "unsupported";
        case ErrorCode::kVulkanError:
            return "Vulkan error";
        case ErrorCode::kCancelled:
            return "cancelled";
        case ErrorCode::kOutOfMemory:
            return "out of memory";
        case ErrorCode::kInvalidOperation:
            return "invalid operation";
        case ErrorCode::kThresholdExceeded:
            return "threshold exceeded";
        case ErrorCode::kDeviceLost:
            return "device lost";
        case ErrorCode::kInternal:
            return "internal error";
    }
    return "unknown error";
}

Error exception_error(const std::string& where, const std::exception* e) {
    if (dynamic_cast<const std::bad_alloc*>(e) != nullptr || dynamic_cast<const std::length_error*>(e) != nullptr) {
        return make_error(ErrorCode::kOutOfMemory, where + ": out of memory (" + e->what() + ")");
    }
    return make_error(ErrorCode::kInternal, where + ": " + (e ? e->what() : "unknown exception"));
}

}  // namespace himalaya
