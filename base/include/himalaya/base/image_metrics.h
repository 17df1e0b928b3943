#pragma once
// Image-quality metrics and the CPU reference of the display transform, for tests and benchmarks.
//
// The display transform is the one TonemappingPass applies: multiply by exposure, ACES filmic
// curve (Narkowicz 2015 fit: x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), clamped to [0,1]), then
// the sRGB encoding. PSNR and SSIM are meant for display-transformed images (values in [0,1]);
// relative_mse for linear HDR values. Metrics read the first min(3, channels) channels common to
// both images and return NaN when the sizes differ or an image is empty.
#include <himalaya/base/color.h>
#include <himalaya/base/host_image.h>

#include <cstdint>

namespace himalaya::base {

// ACES (Narkowicz) of exposure * v, clamped to [0,1]; NaN and negative inputs give 0.
[[nodiscard]] float aces_narkowicz(float v, float exposure = 1.0f);
// The 8-bit value a R8G8B8A8_SRGB (or UNORM with shader-side encoding) target should hold for
// linear radiance v: round(255 * srgb_encode(aces_narkowicz(v, exposure))). Tests of the GPU
// tonemapping pass compare against this with a tolerance of 1.
[[nodiscard]] uint8_t aces_tonemap_srgb8(float v, float exposure = 1.0f);

// exposure x ACES x sRGB on the first three channels (or the only one) of an HDR image; a fourth
// (alpha) channel is copied, clamped to [0,1]. NaN and negative values map to 0.
[[nodiscard]] HostImage display_transform(const HostImage& hdr, float exposure = 1.0f);

// Peak signal-to-noise ratio in dB with peak 1: 10 log10(1 / MSE). +inf for identical images.
[[nodiscard]] double psnr(const HostImage& a, const HostImage& b);

// Mean SSIM (Wang et al. 2004): 11x11 Gaussian window (sigma 1.5), data range 1, K1 = 0.01,
// K2 = 0.03, computed per channel over the valid region (no padding) and averaged over channels.
// 1 for identical images; NaN for images smaller than 11 pixels in either dimension.
[[nodiscard]] double ssim(const HostImage& a, const HostImage& b);

// Mean over pixels and channels of (t - r)^2 / (r^2 + 0.01), OIDN's relative MSE, on linear values.
[[nodiscard]] double relative_mse(const HostImage& test, const HostImage& reference);

// All of the above for one test image against a reference, both linear HDR: PSNR and SSIM after
// display_transform(exposure), relative MSE on the linear values.
struct ImageQuality {
    double psnr = 0.0;
    double ssim = 0.0;
    double relative_mse = 0.0;
};
[[nodiscard]] ImageQuality measure_quality(const HostImage& test, const HostImage& reference, float exposure = 1.0f);

}  // namespace himalaya::base
