// Image-quality metrics and the CPU display-transform reference (see image_metrics.h).
#include <himalaya/base/image_metrics.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace himalaya::base {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Channels two images are compared on, or 0 when they cannot be compared.
uint32_t common_channels(const HostImage& a, const HostImage& b) {
    if (a.empty() || b.empty() || a.width != b.width || a.height != b.height) return 0;
    return std::min({a.channels, b.channels, 3u});
}

}  // namespace

float aces_narkowicz(float v, float exposure) {
    const float x = v * exposure;
    if (!(x > 0.0f)) return 0.0f;  // NaN, zero and negative
    if (std::isinf(x)) return 1.0f;
    constexpr float kA = 2.51f, kB = 0.03f, kC = 2.43f, kD = 0.59f, kE = 0.14f;
    return std::clamp((x * (kA * x + kB)) / (x * (kC * x + kD) + kE), 0.0f, 1.0f);
}

uint8_t aces_tonemap_srgb8(float v, float exposure) {
    return uint8_t(std::lround(255.0f * srgb_encode(aces_narkowicz(v, exposure))));
}

HostImage display_transform(const HostImage& hdr, float exposure) {
    HostImage out(hdr.width, hdr.height, hdr.channels);
    const uint32_t colour = std::min(hdr.channels, 3u);
    for (size_t p = 0; p < hdr.pixel_count(); ++p) {
        for (uint32_t c = 0; c < hdr.channels; ++c) {
            const float v = hdr.pixels[p * hdr.channels + c];
            out.pixels[p * hdr.channels + c] = c < colour ? srgb_encode(aces_narkowicz(v, exposure))
                                                          : (std::isnan(v) ? 0.0f : std::clamp(v, 0.0f, 1.0f));
        }
    }
    return out;
}

double psnr(const HostImage& a, const HostImage& b) {
    const uint32_t channels = common_channels(a, b);
    if (channels == 0) return kNaN;
    double sum = 0.0;
    for (size_t p = 0; p < a.pixel_count(); ++p) {
        for (uint32_t c = 0; c < channels; ++c) {
            const double d = double(a.pixels[p * a.channels + c]) - double(b.pixels[p * b.channels + c]);
            sum += d * d;
        }
    }
    const double mse = sum / double(a.pixel_count() * channels);
    if (mse == 0.0) return std::numeric_limits<double>::infinity();
    return 10.0 * std::log10(1.0 / mse);
}

double ssim(const HostImage& a, const HostImage& b) {
    constexpr int kRadius = 5;
    constexpr int kSize = 2 * kRadius + 1;
    constexpr double kSigma = 1.5;
    constexpr double kC1 = 0.01 * 0.01;
    constexpr double kC2 = 0.03 * 0.03;
    const uint32_t channels = common_channels(a, b);
    if (channels == 0 || a.width < uint32_t(kSize) || a.height < uint32_t(kSize)) return kNaN;

    std::array<double, kSize> window{};
    double window_sum = 0.0;
    for (int i = 0; i < kSize; ++i) {
        window[size_t(i)] = std::exp(-double((i - kRadius) * (i - kRadius)) / (2.0 * kSigma * kSigma));
        window_sum += window[size_t(i)];
    }
    for (double& w : window) w /= window_sum;

    const size_t w = a.width, h = a.height;
    const size_t vw = w - 2 * size_t(kRadius), vh = h - 2 * size_t(kRadius);  // valid region
    // Five moment images (x, y, x^2, y^2, xy), filtered horizontally then vertically.
    std::vector<std::array<double, 5>> row_pass(vw * h);
    double total = 0.0;
    for (uint32_t c = 0; c < channels; ++c) {
        for (size_t y = 0; y < h; ++y) {
            for (size_t x = 0; x < vw; ++x) {
                std::array<double, 5> m{};
                for (int k = 0; k < kSize; ++k) {
                    const size_t p = y * w + x + size_t(k);
                    const double xv = a.pixels[p * a.channels + c];
                    const double yv = b.pixels[p * b.channels + c];
                    const double g = window[size_t(k)];
                    m[0] += g * xv;
                    m[1] += g * yv;
                    m[2] += g * xv * xv;
                    m[3] += g * yv * yv;
                    m[4] += g * xv * yv;
                }
                row_pass[y * vw + x] = m;
            }
        }
        double channel_sum = 0.0;
        for (size_t y = 0; y < vh; ++y) {
            for (size_t x = 0; x < vw; ++x) {
                std::array<double, 5> m{};
                for (int k = 0; k < kSize; ++k) {
                    const std::array<double, 5>& r = row_pass[(y + size_t(k)) * vw + x];
                    for (size_t i = 0; i < 5; ++i) m[i] += window[size_t(k)] * r[i];
                }
                const double mx = m[0], my = m[1];
                const double vx = m[2] - mx * mx, vy = m[3] - my * my, cxy = m[4] - mx * my;
                channel_sum +=
                    ((2.0 * mx * my + kC1) * (2.0 * cxy + kC2)) / ((mx * mx + my * my + kC1) * (vx + vy + kC2));
            }
        }
        total += channel_sum / double(vw * vh);
    }
    return total / channels;
}

double relative_mse(const HostImage& test, const HostImage& reference) {
    const uint32_t channels = common_channels(test, reference);
    if (channels == 0) return kNaN;
    double sum = 0.0;
    for (size_t p = 0; p < test.pixel_count(); ++p) {
        for (uint32_t c = 0; c < channels; ++c) {
            const double t = test.pixels[p * test.channels + c];
            const double r = reference.pixels[p * reference.channels + c];
            sum += (t - r) * (t - r) / (r * r + 1e-2);
        }
    }
    return sum / double(test.pixel_count() * channels);
}

ImageQuality measure_quality(const HostImage& test, const HostImage& reference, float exposure) {
    const HostImage t = display_transform(test, exposure);
    const HostImage r = display_transform(reference, exposure);
    return ImageQuality{psnr(t, r), ssim(t, r), relative_mse(test, reference)};
}

}  // namespace himalaya::base
