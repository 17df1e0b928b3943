// Backend "oidn": Intel Open Image Denoise 2.x through dlopen (see oidn_backend.h).
#include <himalaya/denoise/oidn_backend.h>

#include <dlfcn.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>

namespace himalaya::denoise {

namespace {

// The part of OIDN's C API that this backend uses, declared from its documented ABI: opaque
// handles, enums passed as int, C calling convention.
struct OidnDeviceImpl;
struct OidnFilterImpl;
using OidnDevice = OidnDeviceImpl*;
using OidnFilter = OidnFilterImpl*;
using OidnProgressMonitor = bool (*)(void* user, double n);

constexpr int kOidnDeviceTypeDefault = 0;
constexpr int kOidnFormatFloat3 = 3;
constexpr int kOidnFormatHalf3 = 0x103;
constexpr int kOidnQualityFast = 4;
constexpr int kOidnQualityBalanced = 5;
constexpr int kOidnQualityHigh = 6;

// OIDN error codes, in the order of its OIDNError enum (NONE = 0 ... CANCELLED = 6).
constexpr int kOidnErrorNone = 0;
constexpr int kOidnErrorInvalidArgument = 2;
constexpr int kOidnErrorInvalidOperation = 3;
constexpr int kOidnErrorOutOfMemory = 4;
constexpr int kOidnErrorUnsupportedHardware = 5;
constexpr int kOidnErrorCancelled = 6;

const char* oidn_error_name(int code) {
    static constexpr const char* kNames[] = {
        "NONE",     "UNKNOWN", "INVALID_ARGUMENT", "INVALID_OPERATION", "OUT_OF_MEMORY", "UNSUPPORTED_HARDWARE",
        "CANCELLED"};
    return code >= 0 && code <= kOidnErrorCancelled ? kNames[code] : "UNKNOWN";
}

ErrorCode to_error_code(int code) {
    switch (code) {
        case kOidnErrorInvalidArgument:
        case kOidnErrorInvalidOperation:
            return ErrorCode::kInvalidArgument;
        case kOidnErrorOutOfMemory:
        case kOidnErrorUnsupportedHardware:
            return ErrorCode::kUnsupported;
        case kOidnErrorCancelled:
            return ErrorCode::kCancelled;
        default:
            return ErrorCode::kInternal;
    }
}

constexpr const char* kDefaultLibrary = "libOpenImageDenoise.so.2";

// The loaded library and its entry points; unloaded on destruction.
struct OidnLibrary {
    void* handle = nullptr;

    OidnDevice (*new_device)(int type) = nullptr;
    void (*commit_device)(OidnDevice) = nullptr;
    int (*get_device_error)(OidnDevice, const char** message) = nullptr;
    void (*release_device)(OidnDevice) = nullptr;
    void (*set_device_int)(OidnDevice, const char*, int) = nullptr;  // optional
    OidnFilter (*new_filter)(OidnDevice, const char* type) = nullptr;
    void (*set_shared_filter_image)(OidnFilter, const char* name, void* ptr, int format, size_t width, size_t height,
                                    size_t byte_offset, size_t pixel_byte_stride, size_t row_byte_stride) = nullptr;
    void (*set_filter_bool)(OidnFilter, const char*, bool) = nullptr;
    void (*set_filter_int)(OidnFilter, const char*, int) = nullptr;
    void (*set_filter_float)(OidnFilter, const char*, float) = nullptr;
    void (*set_filter_progress_monitor)(OidnFilter, OidnProgressMonitor, void* user) = nullptr;
    void (*commit_filter)(OidnFilter) = nullptr;
    void (*execute_filter)(OidnFilter) = nullptr;
    void (*release_filter)(OidnFilter) = nullptr;

    OidnLibrary() = default;
    OidnLibrary(const OidnLibrary&) = delete;
    OidnLibrary& operator=(const OidnLibrary&) = delete;
    ~OidnLibrary() {
        if (handle) dlclose(handle);
    }
};

template <typename Fn>
bool resolve(void* handle, const char* symbol, Fn& out) {
    void* p = dlsym(handle, symbol);
    out = reinterpret_cast<Fn>(p);
    return p != nullptr;
}

Result<std::unique_ptr<OidnLibrary>> load_library() {
    const char* override_path = std::getenv(kOidnLibraryEnv);
    const std::string path = override_path && *override_path ? override_path : kDefaultLibrary;
    dlerror();
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char* why = dlerror();
        return make_error(ErrorCode::kNotFound,
                          "OIDN not available: " + path + " not found (dlopen: " + (why ? why : "unknown error") + ")");
    }
    auto lib = std::make_unique<OidnLibrary>();
    lib->handle = handle;
    struct Entry {
        const char* symbol;
        bool ok;
    };
    const Entry entries[] = {
        {"oidnNewDevice", resolve(handle, "oidnNewDevice", lib->new_device)},
        {"oidnCommitDevice", resolve(handle, "oidnCommitDevice", lib->commit_device)},
        {"oidnGetDeviceError", resolve(handle, "oidnGetDeviceError", lib->get_device_error)},
        {"oidnReleaseDevice", resolve(handle, "oidnReleaseDevice", lib->release_device)},
        {"oidnNewFilter", resolve(handle, "oidnNewFilter", lib->new_filter)},
        {"oidnSetSharedFilterImage", resolve(handle, "oidnSetSharedFilterImage", lib->set_shared_filter_image)},
        {"oidnSetFilterBool", resolve(handle, "oidnSetFilterBool", lib->set_filter_bool)},
        {"oidnSetFilterInt", resolve(handle, "oidnSetFilterInt", lib->set_filter_int)},
        {"oidnSetFilterFloat", resolve(handle, "oidnSetFilterFloat", lib->set_filter_float)},
        {"oidnSetFilterProgressMonitorFunction",
         resolve(handle, "oidnSetFilterProgressMonitorFunction", lib->set_filter_progress_monitor)},
        {"oidnCommitFilter", resolve(handle, "oidnCommitFilter", lib->commit_filter)},
        {"oidnExecuteFilter", resolve(handle, "oidnExecuteFilter", lib->execute_filter)},
        {"oidnReleaseFilter", resolve(handle, "oidnReleaseFilter", lib->release_filter)},
    };
    for (const Entry& e : entries) {
        if (!e.ok) {
            return make_error(ErrorCode::kNotFound,
                              "OIDN not available: " + path + " lacks " + e.symbol + " (OIDN 2.x is required)");
        }
    }
    resolve(handle, "oidnSetDeviceInt", lib->set_device_int);
    return lib;
}

int oidn_format(PixelFormat format) {
    return pixel_format_is_half(format) ? kOidnFormatHalf3 : kOidnFormatFloat3;
}

int oidn_quality(DenoiseQuality quality) {
    switch (quality) {
        case DenoiseQuality::kFast:
            return kOidnQualityFast;
        case DenoiseQuality::kBalanced:
            return kOidnQualityBalanced;
        case DenoiseQuality::kHigh:
            return kOidnQualityHigh;
    }
    return kOidnQualityHigh;
}

// OIDN's progress monitor: forwards progress, asks OIDN to stop once the job is cancelled. No
// exception may cross into OIDN, so a throwing progress callback cancels the job instead.
bool progress_monitor(void* user, double n) {
    const auto* control = static_cast<const DenoiseControl*>(user);
    try {
        if (control->cancelled()) return false;
        control->report(float(n));
        return !control->cancelled();
    } catch (...) {
        return false;
    }
}

class OidnBackend final : public DenoiseBackend {
public:
    OidnBackend(std::unique_ptr<OidnLibrary> lib, OidnDevice device, int quality, size_t max_memory_mb)
        : lib_(std::move(lib)), device_(device), quality_(quality), max_memory_mb_(max_memory_mb) {}
    ~OidnBackend() override {
        if (filter_) lib_->release_filter(filter_);
        lib_->release_device(device_);
    }
    OidnBackend(const OidnBackend&) = delete;
    OidnBackend& operator=(const OidnBackend&) = delete;

    [[nodiscard]] std::string_view name() const override { return "oidn"; }

    [[nodiscard]] Status denoise(const DenoiseRequest& request, const DenoiseControl& control) override {
        HIMALAYA_TRY(validate_request(request));
        if (control.cancelled()) return make_error(ErrorCode::kCancelled, "oidn: denoising cancelled");
        const char* stale = nullptr;
        lib_->get_device_error(device_, &stale);  // drop any error left from an earlier job

        const bool has_albedo = request.albedo.data != nullptr;
        const bool has_normal = request.normal.data != nullptr;
        if (filter_ && (has_albedo != filter_albedo_ || has_normal != filter_normal_)) {
            lib_->release_filter(filter_);  // the set of inputs changed: start from a fresh filter
            filter_ = nullptr;
        }
        if (!filter_) {
            filter_ = lib_->new_filter(device_, "RT");
            HIMALAYA_TRY(check("oidnNewFilter"));
            if (!filter_) return make_error(ErrorCode::kInternal, "OIDN oidnNewFilter(\"RT\") returned no filter");
            filter_albedo_ = has_albedo;
            filter_normal_ = has_normal;
        }

        set_image("color", request.color);
        if (has_albedo) set_image("albedo", request.albedo);
        if (has_normal) set_image("normal", request.normal);
        set_image("output", request.output);
        lib_->set_filter_bool(filter_, "hdr", request.hdr);
        lib_->set_filter_bool(filter_, "srgb", request.srgb && !request.hdr);
        lib_->set_filter_bool(filter_, "cleanAux", request.clean_aux);
        lib_->set_filter_int(filter_, "quality", quality_);
        lib_->set_filter_float(filter_, "inputScale", request.input_scale);
        if (max_memory_mb_ > 0) lib_->set_filter_int(filter_, "maxMemoryMB", int(max_memory_mb_));
        const bool monitored = control.cancel != nullptr || bool(control.progress);
        lib_->set_filter_progress_monitor(filter_, monitored ? &progress_monitor : nullptr,
                                          monitored ? const_cast<DenoiseControl*>(&control) : nullptr);
        lib_->commit_filter(filter_);
        Status status = check("commit");
        if (status) {
            lib_->execute_filter(filter_);
            status = check("execute");
        }
        // Never leave OIDN holding a pointer to this call's control.
        if (monitored) lib_->set_filter_progress_monitor(filter_, nullptr, nullptr);
        if (!status && status.error().code == ErrorCode::kCancelled) {
            return make_error(ErrorCode::kCancelled, "oidn: denoising cancelled");
        }
        if (!status) return status;
        if (control.cancelled()) return make_error(ErrorCode::kCancelled, "oidn: denoising cancelled");
        set_opaque_alpha(request.output);
        return {};
    }

private:
    // OIDN writes RGB only; a 4-channel output gets alpha 1, as HostImageView::store gives it.
    static void set_opaque_alpha(const HostImageView& view) {
        if (view.format != PixelFormat::kFloat4 && view.format != PixelFormat::kHalf4) return;
        const bool half = pixel_format_is_half(view.format);
        const uint16_t half_one = 0x3c00;  // 1.0 in binary16
        const float float_one = 1.0f;
        for (uint32_t y = 0; y < view.height; ++y) {
            auto* row = static_cast<std::byte*>(view.data) + size_t(y) * view.effective_row_stride();
            for (uint32_t x = 0; x < view.width; ++x) {
                std::byte* pixel = row + size_t(x) * view.effective_pixel_stride();
                if (half) {
                    std::memcpy(pixel + 3 * sizeof(uint16_t), &half_one, sizeof(half_one));
                } else {
                    std::memcpy(pixel + 3 * sizeof(float), &float_one, sizeof(float_one));
                }
            }
        }
    }

    void set_image(const char* name, const HostImageView& view) {
        lib_->set_shared_filter_image(filter_, name, view.data, oidn_format(view.format), view.width, view.height, 0,
                                      view.effective_pixel_stride(), view.effective_row_stride());
    }

    // The first error OIDN stored on this thread since the last query, as an Error.
    [[nodiscard]] Status check(const char* stage) const {
        const char* message = nullptr;
        const int code = lib_->get_device_error(device_, &message);
        if (code == kOidnErrorNone) return {};
        return make_error(to_error_code(code), std::string("OIDN ") + stage + " failed (" + oidn_error_name(code) +
                                                   "): " + (message ? message : "no message"));
    }

    std::unique_ptr<OidnLibrary> lib_;  // first member: unloaded last
    OidnDevice device_ = nullptr;
    OidnFilter filter_ = nullptr;
    bool filter_albedo_ = false;
    bool filter_normal_ = false;
    int quality_ = kOidnQualityHigh;
    size_t max_memory_mb_ = 0;
};

}  // namespace

Result<std::unique_ptr<DenoiseBackend>> create_oidn_backend(const DenoiseBackendOptions& options) {
    HIMALAYA_TRY(validate_backend_options(options));
    auto quality = parse_denoise_quality(options.quality);
    if (!quality) return quality.error();
    auto lib = load_library();
    if (!lib) return lib.error();
    OidnLibrary& api = **lib;
    OidnDevice device = api.new_device(kOidnDeviceTypeDefault);
    if (!device) {
        const char* message = nullptr;
        const int code = api.get_device_error(nullptr, &message);
        return make_error(code == kOidnErrorNone ? ErrorCode::kUnsupported : to_error_code(code),
                          std::string("OIDN device creation failed (") + oidn_error_name(code) +
                              "): " + (message ? message : "no message"));
    }
    if (options.threads > 0 && api.set_device_int) api.set_device_int(device, "numThreads", int(options.threads));
    api.commit_device(device);
    const char* message = nullptr;
    const int code = api.get_device_error(device, &message);
    if (code != kOidnErrorNone) {
        Error error =
            make_error(to_error_code(code), std::string("OIDN device commit failed (") + oidn_error_name(code) +
                                                "): " + (message ? message : "no message"));
        api.release_device(device);
        return error;
    }
    return std::unique_ptr<DenoiseBackend>(
        std::make_unique<OidnBackend>(std::move(*lib), device, oidn_quality(*quality), options.max_memory_mb));
}

}  // namespace himalaya::denoise
