#pragma once
// The interface every denoiser backend implements (à-trous, OIDN-compatible UNet, real OIDN via
// dlopen). One module per backend: himalaya::denoise_atrous, _unet, _oidn; himalaya::denoise_backends
// picks one by name. Backends run on host memory described by
// strided views, so they can read the Denoiser's mapped staging buffers in place.
//
// Threading: a backend object is used by one thread at a time (the Denoiser's worker, or the CLI).
// `DenoiseControl::cancel` may be set from any thread; backends poll it between steps and return
// ErrorCode::kCancelled promptly.
#include <himalaya/base/result.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <string_view>

namespace himalaya::denoise {

// Element type of a host image view. Three or four channels; only RGB is read or written.
enum class PixelFormat { kFloat3, kFloat4, kHalf3, kHalf4 };

[[nodiscard]] constexpr size_t pixel_format_size(PixelFormat f) {
    switch (f) {
        case PixelFormat::kFloat3:
            return 12;
        case PixelFormat::kFloat4:
            return 16;
        case PixelFormat::kHalf3:
            return 6;
        case PixelFormat::kHalf4:
            return 8;
    }
    return 0;
}
[[nodiscard]] constexpr bool pixel_format_is_half(PixelFormat f) {
    return f == PixelFormat::kHalf3 || f == PixelFormat::kHalf4;
}

// A view of host pixels. pixel_stride / row_stride of 0 mean "tightly packed".
struct HostImageView {
    void* data = nullptr;
    PixelFormat format = PixelFormat::kFloat4;
    uint32_t width = 0;
    uint32_t height = 0;
    size_t pixel_stride = 0;
    size_t row_stride = 0;

    [[nodiscard]] bool valid() const { return data != nullptr && width > 0 && height > 0; }
    [[nodiscard]] size_t effective_pixel_stride() const {
        return pixel_stride ? pixel_stride : pixel_format_size(format);
    }
    [[nodiscard]] size_t effective_row_stride() const {
        return row_stride ? row_stride : effective_pixel_stride() * width;
    }
    // Reads channel c (0..2) of pixel (x, y) as float.
    [[nodiscard]] float load(uint32_t x, uint32_t y, uint32_t c) const;
    // Writes channel c (0..2) of pixel (x, y); for 4-channel formats store() of c == 2 also sets
    // alpha to 1 so the output never carries undefined alpha.
    void store(uint32_t x, uint32_t y, uint32_t c, float v) const;
};

// One denoising job. color and output are required; albedo and normal are optional (normal only
// with albedo, as in OIDN). Output may alias color.
struct DenoiseRequest {
    HostImageView color;
    HostImageView albedo;  // data == nullptr: absent
    HostImageView normal;  // data == nullptr: absent
    HostImageView output;
    bool hdr = true;                                              // color is linear HDR radiance
    bool srgb = false;                                            // LDR color is sRGB-encoded (only when hdr == false)
    bool clean_aux = true;                                        // albedo/normal are noise-free (accumulated)
    float input_scale = std::numeric_limits<float>::quiet_NaN();  // NaN: automatic exposure
};

// Cancellation and progress hooks for a running job.
struct DenoiseControl {
    const std::atomic<bool>* cancel = nullptr;  // polled between steps; may be null
    std::function<void(float)> progress;        // 0..1, may be empty; called on the job's thread

    [[nodiscard]] bool cancelled() const { return cancel && cancel->load(std::memory_order_acquire); }
    void report(float fraction) const {
        if (progress) progress(fraction);
    }
};

// Quality levels accepted in DenoiseBackendOptions::quality (OIDN's FAST / BALANCED / HIGH).
enum class DenoiseQuality { kFast, kBalanced, kHigh };

// Parses "fast", "balanced" or "high" ("" means "high"); kInvalidArgument lists the accepted names.
[[nodiscard]] Result<DenoiseQuality> parse_denoise_quality(std::string_view name);

// Backend selection and settings.
struct DenoiseBackendOptions {
    std::string name = "atrous";   // "atrous", "unet", "oidn"
    std::string weights;           // .tza file or a folder of OIDN weights (unet); "" = HIMALAYA_WEIGHTS
    std::string quality = "high";  // "fast", "balanced", "high"
    uint32_t threads = 0;          // 0 = all hardware threads
    size_t max_memory_mb = 0;      // 0 = backend default (tiling cap)
    // Where the engine's Denoiser runs it: "cpu" (this backend on host images, the worker thread),
    // "gpu" (its GPU stage recorded into the frame, DenoiserOptions::gpu_stage_factory; an error
    // if it has none), "auto" (the GPU stage on a discrete/integrated/virtual GPU when the backend
    // has one, else the CPU). Backends on host images ignore it.
    std::string device = "cpu";
};

// "cpu", "gpu" or "auto"; kInvalidArgument lists the accepted names.
[[nodiscard]] Status validate_denoise_device(std::string_view device);

// Most worker threads a backend accepts (DenoiseBackendOptions::threads): beyond this, thread
// pools fail to start (oneDNN's OpenMP pool crashed at 65536 before the limit existed).
inline constexpr uint32_t kMaxDenoiseThreads = 1024;

// kInvalidArgument for options no backend can honour (today: more than kMaxDenoiseThreads
// threads). Every create_*_backend calls it first.
[[nodiscard]] Status validate_backend_options(const DenoiseBackendOptions& options);

class DenoiseBackend {
public:
    virtual ~DenoiseBackend() = default;
    [[nodiscard]] virtual std::string_view name() const = 0;
    // Runs one job synchronously. Returns kCancelled if control.cancel was set, kInvalidArgument for
    // inconsistent views, other codes for backend failures. Never throws.
    [[nodiscard]] virtual Status denoise(const DenoiseRequest& request, const DenoiseControl& control) = 0;
    // Whether requests with these auxiliary images can run (e.g. the unet's weights take that many
    // input channels), so a mismatch fails before any work; the error is the one denoise() would
    // return. Default: every combination is accepted.
    [[nodiscard]] virtual Status check_inputs(bool /*albedo*/, bool /*normal*/) const { return {}; }
    // Floating-point operations for one job of this size, or 0 when not meaningful (benchmarks).
    [[nodiscard]] virtual double flops(uint32_t /*width*/, uint32_t /*height*/) const { return 0.0; }
    // What the last job ran with beyond the name, for messages (unet: "weights <file>"); may be empty.
    [[nodiscard]] virtual std::string detail() const { return {}; }
};

// A function that makes a backend from its options (see <himalaya/denoise/backends.h> for the one
// that knows every backend of this project by name). Must be callable from any thread.
using BackendFactory = std::function<Result<std::unique_ptr<DenoiseBackend>>(const DenoiseBackendOptions&)>;

// Checks that a request's views are present, consistent in size and non-overlapping where needed;
// the message names the offending input ("albedo is 640x480 but color is 1280x720").
[[nodiscard]] Status validate_request(const DenoiseRequest& request);

}  // namespace himalaya::denoise
