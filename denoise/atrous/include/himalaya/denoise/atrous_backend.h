#pragma once
// Backend "atrous": the weight-free default denoiser. An edge-avoiding à-trous wavelet filter
// (Dammertz et al. 2010, with SVGF-style variance-guided luminance stopping, Schied et al. 2017)
// on the CPU, guided by albedo and normal when given.
//
// Per job: the views are converted once into contiguous float buffers (NaN/Inf become 0, HDR
// radiance is clamped at 0, albedo to [0,1], normals normalised); the radiance is scaled by
// input_scale (NaN: automatic exposure to mid grey, as OIDN does) and divided by max(albedo, eps)
// (demodulation); fireflies are clamped against the third-brightest pixel of their 5x5
// neighbourhood; a per-pixel noise variance is estimated from the guided 5x5 neighbourhood; then
// `iterations` passes of the 5x5 B3-spline kernel with step 2^i weigh each tap by luminance
// (distance to the guided 3x3 mean at the centre, sigma scaled by the 3x3-filtered noise standard
// deviation, which each pass propagates with the squared weights), normal (dot product power)
// and albedo (Gaussian distance) similarity. The result is remodulated, unscaled and written to
// the output. The output is written only at the end, so it may alias any input; a cancelled job
// leaves it untouched. Results are bit-identical for any thread count. With clean_aux == false the guides
// are trusted less (normal power / 4, albedo sigma x 2.5). LDR sRGB input is filtered linearly.
//
// Memory: 60 bytes per pixel of scratch (15 float planes, kept between jobs), plus a few rows
// per thread. Speed at 1920x1080 (SSE2, measured on a 16-core Xeon): about 0.45 s of one core
// per pass; the default 5-pass job takes 2.7 s on one thread, 0.33 s on 16.
//
// Threading: one job at a time per object (DenoiseBackend's rule); the job's rows are split over
// `threads` std::threads that live only for one pass.
#include <himalaya/denoise/denoise_backend.h>

#include <cstdint>
#include <memory>

namespace himalaya::denoise {

// Tuning of the à-trous filter. The defaults suit clean (accumulated) auxiliary images.
struct AtrousSettings {
    uint32_t iterations = 5;         // passes; pass i samples taps 2^i pixels apart (1..8)
    float sigma_luminance = 4.0f;    // luminance stop, in filtered noise standard deviations
    uint32_t normal_power_log2 = 7;  // normal weight = max(0, dot)^(2^this), 0..8; 7: power 128
    float sigma_albedo = 0.1f;       // albedo weight = exp(-|delta albedo|^2 / sigma^2)
    bool suppress_fireflies = true;  // clamp outliers before filtering (removes a little energy)
    float firefly_factor = 2.0f;     // clamp to this times the 3rd-brightest of the 24 neighbours
    uint32_t threads = 0;            // 0: std::thread::hardware_concurrency()
};

class AtrousBackend final : public DenoiseBackend {
public:
    explicit AtrousBackend(AtrousSettings settings = {});
    ~AtrousBackend() override;
    AtrousBackend(const AtrousBackend&) = delete;
    AtrousBackend& operator=(const AtrousBackend&) = delete;

    [[nodiscard]] std::string_view name() const override { return "atrous"; }
    // Denoises request (validated first). kCancelled when control.cancel is set before or during
    // the job (checked between passes and every few rows); the output is then left unchanged.
    [[nodiscard]] Status denoise(const DenoiseRequest& request, const DenoiseControl& control) override;
    // Approximate floating-point operations of one job (about 1300 FLOPs a pixel per pass).
    [[nodiscard]] double flops(uint32_t width, uint32_t height) const override;

    [[nodiscard]] const AtrousSettings& settings() const { return settings_; }

private:
    struct Scratch;  // working buffers, kept between jobs
    AtrousSettings settings_;
    std::unique_ptr<Scratch> scratch_;
};

// The settings the generic options select (threads; quality "fast" runs 4 passes,
// "balanced"/"high" 5), shared by the CPU backend and the GPU stage. kInvalidArgument for invalid
// options or an unknown quality name.
[[nodiscard]] Result<AtrousSettings> atrous_settings(const DenoiseBackendOptions& options);

// Creates the atrous backend from the generic options (atrous_settings). kInvalidArgument as
// atrous_settings reports it. Never kNotFound.
[[nodiscard]] Result<std::unique_ptr<DenoiseBackend>> create_atrous_backend(const DenoiseBackendOptions& options);

}  // namespace himalaya::denoise
