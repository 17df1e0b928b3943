// Display transform reference and image metrics against hand-computed values.
#include <himalaya/base/image_metrics.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace himalaya::base {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

HostImage constant_image(uint32_t w, uint32_t h, uint32_t c, float v) {
    return HostImage(w, h, c, v);
}

TEST(ImageMetricsDisplay, AcesNarkowiczKnownValues) {
    EXPECT_EQ(aces_narkowicz(0.0f), 0.0f);
    EXPECT_NEAR(aces_narkowicz(1.0f), 2.54f / 3.16f, 1e-6f);  // (2.51 + 0.03) / (2.43 + 0.59 + 0.14)
    EXPECT_NEAR(aces_narkowicz(0.18f), 0.2668989f, 1e-6f);
    EXPECT_NEAR(aces_narkowicz(0.5f, 2.0f), aces_narkowicz(1.0f), 1e-7f);  // exposure multiplies
    EXPECT_EQ(aces_narkowicz(1e6f), 1.0f);                                 // the curve tends to 2.51/2.43 > 1: clamped
    EXPECT_EQ(aces_narkowicz(kInf), 1.0f);
    EXPECT_EQ(aces_narkowicz(kNaN), 0.0f);
    EXPECT_EQ(aces_narkowicz(-3.0f), 0.0f);
}

TEST(ImageMetricsDisplay, SrgbEncodeKnownValues) {
    EXPECT_EQ(srgb_encode(0.0f), 0.0f);
    EXPECT_NEAR(srgb_encode(1.0f), 1.0f, 1e-6f);
    EXPECT_NEAR(srgb_encode(0.5f), 0.735357f, 1e-5f);
    EXPECT_NEAR(srgb_encode(0.002f), 0.02584f, 1e-6f);  // linear segment: 12.92 x
    EXPECT_EQ(srgb_encode(2.0f), srgb_encode(1.0f));
    EXPECT_EQ(srgb_encode(-1.0f), 0.0f);
    EXPECT_EQ(srgb_encode(kNaN), 0.0f);
}

TEST(ImageMetricsDisplay, Srgb8Reference) {
    EXPECT_EQ(aces_tonemap_srgb8(0.0f), 0);
    EXPECT_EQ(aces_tonemap_srgb8(1.0f), 232);   // round(255 * 0.90823)
    EXPECT_EQ(aces_tonemap_srgb8(0.18f), 141);  // round(255 * 0.55346)
    EXPECT_EQ(aces_tonemap_srgb8(4.0f), 252);
    EXPECT_EQ(aces_tonemap_srgb8(0.25f, 4.0f), 232);
    EXPECT_EQ(aces_tonemap_srgb8(1e9f), 255);
    EXPECT_EQ(aces_tonemap_srgb8(kNaN), 0);
    EXPECT_EQ(aces_tonemap_srgb8(-1.0f), 0);
    // Monotonic over a sweep.
    uint8_t previous = 0;
    for (float v = 0.0f; v < 64.0f; v = v * 1.01f + 1e-4f) {
        const uint8_t q = aces_tonemap_srgb8(v);
        EXPECT_GE(q, previous);
        previous = q;
    }
}

TEST(ImageMetricsDisplay, TransformsColourAndKeepsAlpha) {
    HostImage hdr(2, 1, 4);
    const float values[] = {1.0f, 0.18f, kNaN, 0.25f, -1.0f, kInf, 0.5f, 2.0f};
    for (size_t i = 0; i < 8; ++i) hdr.pixels[i] = values[i];
    const HostImage ldr = display_transform(hdr, 1.0f);
    ASSERT_EQ(ldr.width, 2u);
    ASSERT_EQ(ldr.channels, 4u);
    EXPECT_NEAR(ldr.pixels[0], 0.9082305f, 1e-5f);
    EXPECT_NEAR(ldr.pixels[1], 0.5534576f, 1e-5f);
    EXPECT_EQ(ldr.pixels[2], 0.0f);   // NaN
    EXPECT_EQ(ldr.pixels[3], 0.25f);  // alpha copied
    EXPECT_EQ(ldr.pixels[4], 0.0f);   // negative
    EXPECT_NEAR(ldr.pixels[5], 1.0f, 1e-6f);
    EXPECT_NEAR(ldr.pixels[6], 0.8073189f, 1e-5f);
    EXPECT_EQ(ldr.pixels[7], 1.0f);  // alpha clamped

    const HostImage grey = display_transform(constant_image(3, 2, 1, 0.5f), 2.0f);
    ASSERT_EQ(grey.channels, 1u);
    for (float v : grey.pixels) EXPECT_NEAR(v, 0.9082305f, 1e-5f);
}

TEST(ImageMetricsPsnr, IdenticalIsInfiniteAndOffsetsAreExact) {
    const HostImage a = constant_image(16, 16, 3, 0.5f);
    EXPECT_TRUE(std::isinf(psnr(a, a)));
    EXPECT_NEAR(psnr(a, constant_image(16, 16, 3, 0.6f)), 20.0, 1e-4);   // MSE 0.01
    EXPECT_NEAR(psnr(a, constant_image(16, 16, 3, 0.49f)), 40.0, 1e-3);  // MSE 1e-4
    // Half the pixels off by 0.2: MSE 0.02, PSNR 10 log10(50).
    HostImage b = a;
    for (size_t p = 0; p < b.pixel_count(); p += 2) {
        for (uint32_t c = 0; c < 3; ++c) b.pixels[p * 3 + c] += 0.2f;
    }
    EXPECT_NEAR(psnr(a, b), 10.0 * std::log10(50.0), 1e-4);
    // RGBA against RGB compares the colour channels only.
    HostImage rgba = constant_image(16, 16, 4, 0.6f);
    for (size_t p = 0; p < rgba.pixel_count(); ++p) rgba.pixels[p * 4 + 3] = 123.0f;
    EXPECT_NEAR(psnr(a, rgba), 20.0, 1e-4);
    EXPECT_TRUE(std::isnan(psnr(a, constant_image(16, 15, 3, 0.5f))));
    EXPECT_TRUE(std::isnan(psnr(a, HostImage())));
}

TEST(ImageMetricsSsim, KnownValues) {
    const HostImage a = constant_image(24, 20, 3, 0.5f);
    EXPECT_DOUBLE_EQ(ssim(a, a), 1.0);
    // Constant images: structure terms are C2/C2; SSIM = (2 mx my + C1) / (mx^2 + my^2 + C1).
    const double c1 = 1e-4;
    const double expected = (2.0 * 0.5 * 0.6 + c1) / (0.25 + 0.36 + c1);
    EXPECT_NEAR(ssim(a, constant_image(24, 20, 3, 0.6f)), expected, 1e-6);

    // A checkerboard (variance 0.09) against its mean: no shared structure, so SSIM is about
    // (2 * 0.25 + C1) C2 / ((0.5 + C1)(0.09 + C2)) = 0.0099.
    HostImage checker(24, 20, 1);
    for (uint32_t y = 0; y < 20; ++y) {
        for (uint32_t x = 0; x < 24; ++x) checker.at(x, y, 0) = ((x + y) & 1) ? 0.8f : 0.2f;
    }
    const double s = ssim(checker, constant_image(24, 20, 1, 0.5f));
    EXPECT_NEAR(s, (0.5 + c1) * 9e-4 / ((0.5 + c1) * (0.09 + 9e-4)), 2e-3);
    EXPECT_NEAR(ssim(checker, constant_image(24, 20, 1, 0.5f)), ssim(constant_image(24, 20, 1, 0.5f), checker), 1e-12);
    EXPECT_TRUE(std::isnan(ssim(constant_image(10, 20, 3, 0.5f), constant_image(10, 20, 3, 0.5f))));
}

TEST(ImageMetricsRelativeMse, KnownValues) {
    HostImage ref(2, 1, 3);
    HostImage test(2, 1, 3);
    // Pixel 0: r = 1, t = 1.1 -> 0.01 / 1.01. Pixel 1: r = 0, t = 0.1 -> 0.01 / 0.01 = 1.
    for (uint32_t c = 0; c < 3; ++c) {
        ref.at(0, 0, c) = 1.0f;
        test.at(0, 0, c) = 1.1f;
        ref.at(1, 0, c) = 0.0f;
        test.at(1, 0, c) = 0.1f;
    }
    EXPECT_NEAR(relative_mse(test, ref), (0.01 / 1.01 + 1.0) / 2.0, 1e-6);
    EXPECT_EQ(relative_mse(ref, ref), 0.0);
    EXPECT_TRUE(std::isnan(relative_mse(ref, HostImage(3, 1, 3))));
}

TEST(ImageMetricsQuality, CombinesTheMetrics) {
    const HostImage ref = constant_image(16, 16, 3, 1.0f);
    const HostImage test = constant_image(16, 16, 3, 1.1f);
    const ImageQuality q = measure_quality(test, ref, 1.0f);
    EXPECT_NEAR(q.psnr, psnr(display_transform(test), display_transform(ref)), 1e-9);
    EXPECT_NEAR(q.ssim, ssim(display_transform(test), display_transform(ref)), 1e-9);
    EXPECT_NEAR(q.relative_mse, 0.01 / 1.01, 1e-5);
}

}  // namespace
}  // namespace himalaya::base
