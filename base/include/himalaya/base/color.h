#pragma once
// Colour maths shared by every module: the one sRGB transfer function, the one luminance, the one
// OIDN automatic exposure. GLSL mirrors live in shaders/common/ (tonemap.glsl).
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace himalaya::base {

// Rec. 709 / sRGB luminance weights (the exact values OIDN uses).
inline constexpr float kLuminanceR = 0.212671f;
inline constexpr float kLuminanceG = 0.715160f;
inline constexpr float kLuminanceB = 0.072169f;

[[nodiscard]] inline float luminance(float r, float g, float b) {
    return kLuminanceR * r + kLuminanceG * g + kLuminanceB * b;
}

// The IEC 61966-2-1 sRGB transfer curve and its inverse, unclamped (linear segment below 0.0031308
// / 0.04045). For values in [0, 1]; callers clamp where they need to.
[[nodiscard]] inline float srgb_from_linear(float y) {
    return y <= 0.0031308f ? 12.92f * y : 1.055f * std::pow(y, 1.0f / 2.4f) - 0.055f;
}
[[nodiscard]] inline float linear_from_srgb(float x) {
    return x <= 0.04045f ? x / 12.92f : std::pow((x + 0.055f) / 1.055f, 2.4f);
}

// Display encoding of a linear value: NaN -> 0, clamped to [0, 1], then the sRGB curve.
[[nodiscard]] inline float srgb_encode(float linear) {
    return srgb_from_linear(std::isnan(linear) ? 0.0f : std::clamp(linear, 0.0f, 1.0f));
}

// OIDN's automatic input scale for HDR colour: the image is cut into ceil(w/16) x ceil(h/16) bins
// (bin edges at i*h/bins), the mean luminance of each bin is taken (NaN -> 0, negatives -> 0),
// and the scale brings the geometric mean of the bins brighter than 1e-8 to 0.18; 1 when none is.
// `load(x, y, rgb)` writes the three linear channels of pixel (x, y) into rgb[0..2].
template <typename LoadRgb>
[[nodiscard]] float oidn_autoexposure(uint32_t width, uint32_t height, LoadRgb&& load) {
    constexpr uint32_t kBin = 16;
    constexpr double kKey = 0.18;
    constexpr double kEps = 1e-8;
    const uint32_t bins_y = (height + kBin - 1) / kBin;
    const uint32_t bins_x = (width + kBin - 1) / kBin;
    double log_sum = 0.0;
    uint64_t count = 0;
    for (uint32_t i = 0; i < bins_y; ++i) {
        const uint32_t y0 = uint32_t(uint64_t(i) * height / bins_y);
        const uint32_t y1 = uint32_t(uint64_t(i + 1) * height / bins_y);
        for (uint32_t j = 0; j < bins_x; ++j) {
            const uint32_t x0 = uint32_t(uint64_t(j) * width / bins_x);
            const uint32_t x1 = uint32_t(uint64_t(j + 1) * width / bins_x);
            double sum = 0.0;
            for (uint32_t y = y0; y < y1; ++y) {
                for (uint32_t x = x0; x < x1; ++x) {
                    float rgb[3];
                    load(x, y, rgb);
                    double c[3];
                    for (int k = 0; k < 3; ++k) c[k] = std::isnan(rgb[k]) ? 0.0 : std::max(double(rgb[k]), 0.0);
                    sum += double(kLuminanceR) * c[0] + double(kLuminanceG) * c[1] + double(kLuminanceB) * c[2];
                }
            }
            const double mean = sum / double(uint64_t(y1 - y0) * (x1 - x0));
            if (mean > kEps) {
                log_sum += std::log2(mean);
                ++count;
            }
        }
    }
    if (count == 0) return 1.0f;
    return float(kKey / std::exp2(log_sum / double(count)));
}

}  // namespace himalaya::base
