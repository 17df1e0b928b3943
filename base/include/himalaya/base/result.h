#pragma once
// Error values used at every public boundary of Himalaya (no exception escapes the library).
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace himalaya {

// What kind of failure an Error reports; lets callers branch without parsing messages.
enum class ErrorCode {
    kInvalidArgument,    // the caller passed something out of range or inconsistent
    kNotFound,           // a file, device, layer, backend or tensor that does not exist
    kIoError,            // reading or writing a file failed
    kFormatError,        // a file exists but its contents are malformed or unsupported
    kUnsupported,        // the device or build lacks a needed feature
    kVulkanError,        // a Vulkan call failed (see Error::vk_result)
    kCancelled,          // work was cancelled on request
    kOutOfMemory,        // a host or device allocation failed (also VK_ERROR_OUT_OF_*_MEMORY)
    kInvalidOperation,   // the call is not allowed in the object's current state
    kThresholdExceeded,  // a measured value is above the limit the caller set (e.g. --maxerror)
    kDeviceLost,         // VK_ERROR_DEVICE_LOST: the device must be recreated
    kInternal,           // an invariant broke; a bug in Himalaya
};

// Name of a code, e.g. "invalid operation".
[[nodiscard]] const char* error_code_name(ErrorCode code);

// A failure: a code, a message a user can act on, and the failing VkResult if any (as its integer
// value, 0 = VK_SUCCESS = none; base has no Vulkan dependency, see <himalaya/rhi/vk_result.h>).
struct Error {
    ErrorCode code = ErrorCode::kInternal;
    std::string message;
    int32_t vk_result = 0;
};

// Either a value or an Error (vk-bootstrap style). Check with `if (!r)` before using `*r`.
template <typename T>
class [[nodiscard]] Result {
public:
    Result(T value) : data_(std::move(value)) {}      // NOLINT(google-explicit-constructor)
    Result(Error error) : data_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

    [[nodiscard]] bool has_value() const { return data_.index() == 0; }
    explicit operator bool() const { return has_value(); }

    T& value() & { return std::get<0>(data_); }
    const T& value() const& { return std::get<0>(data_); }
    T&& value() && { return std::get<0>(std::move(data_)); }
    T& operator*() & { return value(); }
    const T& operator*() const& { return value(); }
    T&& operator*() && { return std::move(*this).value(); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }

    [[nodiscard]] const Error& error() const { return std::get<1>(data_); }

private:
    std::variant<T, Error> data_;
};

// Result of an operation that yields nothing but may fail.
class [[nodiscard]] Status {
public:
    Status() = default;
    Status(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
    [[nodiscard]] bool ok() const { return !error_.has_value(); }
    explicit operator bool() const { return ok(); }
    [[nodiscard]] const Error& error() const { return *error_; }

private:
    std::optional<Error> error_;
};

inline Error make_error(ErrorCode code, std::string message, int32_t vk_result = 0) {
    return Error{code, std::move(message), vk_result};
}

// The Error of an exception caught at a public boundary: std::bad_alloc (and std::length_error
// from a container) become kOutOfMemory, anything else kInternal. `where` names the call.
[[nodiscard]] Error exception_error(const std::string& where, const std::exception* e);

}  // namespace himalaya

// Propagates an Error out of a function returning Result<T> or Status.
#define HIMALAYA_TRY(expr)                                              \
    do {                                                                \
        auto&& himalaya_try_result_ = (expr);                           \
        if (!himalaya_try_result_) return himalaya_try_result_.error(); \
    } while (false)
