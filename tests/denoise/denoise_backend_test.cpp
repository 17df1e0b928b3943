// HostImageView load/store over every format and stride, request validation and the factory.
#include <himalaya/base/half.h>
#include <himalaya/denoise/backends.h>
#include <himalaya/denoise/denoise_backend.h>
#include <himalaya/denoise/oidn_backend.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

constexpr unsigned char kFill = 0xab;

struct Layout {
    PixelFormat format;
    size_t pixel_stride;  // 0: packed
    size_t row_stride;    // 0: packed
};

float read_float(const std::vector<unsigned char>& bytes, size_t offset) {
    float f;
    std::memcpy(&f, bytes.data() + offset, sizeof(f));
    return f;
}

uint16_t read_half(const std::vector<unsigned char>& bytes, size_t offset) {
    uint16_t h;
    std::memcpy(&h, bytes.data() + offset, sizeof(h));
    return h;
}

// Values exactly representable in binary16, distinct per pixel and channel.
float test_value(uint32_t x, uint32_t y, uint32_t c) {
    return float(x) * 0.5f - float(y) * 2.0f + float(c) * 0.25f;
}

TEST(DenoiseBackendView, LoadStoreEveryFormatAndStride) {
    const uint32_t w = 5, h = 3;
    const Layout layouts[] = {
        {PixelFormat::kFloat3, 0, 0}, {PixelFormat::kFloat3, 16, 0},   {PixelFormat::kFloat3, 0, 72},
        {PixelFormat::kFloat4, 0, 0}, {PixelFormat::kFloat4, 20, 112}, {PixelFormat::kHalf3, 0, 0},
        {PixelFormat::kHalf3, 8, 48}, {PixelFormat::kHalf4, 0, 0},     {PixelFormat::kHalf4, 0, 48},
    };
    for (const Layout& layout : layouts) {
        HostImageView view;
        view.format = layout.format;
        view.width = w;
        view.height = h;
        view.pixel_stride = layout.pixel_stride;
        view.row_stride = layout.row_stride;
        const size_t ps = layout.pixel_stride ? layout.pixel_stride : pixel_format_size(layout.format);
        const size_t rs = layout.row_stride ? layout.row_stride : ps * w;
        ASSERT_EQ(view.effective_pixel_stride(), ps);
        ASSERT_EQ(view.effective_row_stride(), rs);
        std::vector<unsigned char> bytes(rs * h, kFill);
        view.data = bytes.data();
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) {
                for (uint32_t c = 0; c < 3; ++c) view.store(x, y, c, test_value(x, y, c));
            }
        }
        const bool half = pixel_format_is_half(layout.format);
        const bool alpha = layout.format == PixelFormat::kFloat4 || layout.format == PixelFormat::kHalf4;
        const size_t channel = half ? 2 : 4;
        const size_t written = channel * (alpha ? 4 : 3);
        for (uint32_t y = 0; y < h; ++y) {
            for (uint32_t x = 0; x < w; ++x) {
                const size_t base = y * rs + x * ps;
                for (uint32_t c = 0; c < 3; ++c) {
                    EXPECT_EQ(view.load(x, y, c), test_value(x, y, c));
                    const size_t at = base + c * channel;
                    if (half) {
                        EXPECT_EQ(read_half(bytes, at), float_to_half(test_value(x, y, c)));
                    } else {
                        EXPECT_EQ(read_float(bytes, at), test_value(x, y, c));
                    }
                }
                if (alpha) {
                    if (half) {
                        EXPECT_EQ(read_half(bytes, base + 3 * channel), 0x3c00) << "alpha is 1";
                    } else {
                        EXPECT_EQ(read_float(bytes, base + 3 * channel), 1.0f) << "alpha is 1";
                    }
                }
                // Padding between pixels stays untouched.
                for (size_t b = base + written; b < base + ps; ++b) EXPECT_EQ(bytes[b], kFill);
            }
            for (size_t b = y * rs + w * ps; b < (y + 1) * rs; ++b) EXPECT_EQ(bytes[b], kFill) << "row padding";
        }
    }
}

// A request over caller-owned RGBA32F buffers.
struct Buffers {
    std::vector<float> color, albedo, normal, output;
    DenoiseRequest request;
    Buffers(uint32_t w, uint32_t h, bool aux)
        : color(size_t(w) * h * 4), albedo(size_t(w) * h * 4), normal(size_t(w) * h * 4), output(size_t(w) * h * 4) {
        auto view = [&](std::vector<float>& v) { return HostImageView{v.data(), PixelFormat::kFloat4, w, h, 0, 0}; };
        request.color = view(color);
        request.output = view(output);
        if (aux) {
            request.albedo = view(albedo);
            request.normal = view(normal);
        }
    }
};

TEST(DenoiseBackendValidate, AcceptsConsistentRequests) {
    Buffers b(8, 4, true);
    EXPECT_TRUE(validate_request(b.request));
    b.request.output = b.request.color;  // in place
    EXPECT_TRUE(validate_request(b.request));
    b.request.normal = {};
    EXPECT_TRUE(validate_request(b.request));
    b.request.albedo = {};
    EXPECT_TRUE(validate_request(b.request));
}

TEST(DenoiseBackendValidate, NamesTheMismatchedInput) {
    Buffers b(1280, 720, false);
    std::vector<float> small(size_t(640) * 480 * 4);
    b.request.albedo = HostImageView{small.data(), PixelFormat::kFloat4, 640, 480, 0, 0};
    Status s = validate_request(b.request);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(s.error().message, "albedo is 640x480 but color is 1280x720");

    b.request.albedo = {};
    b.request.output.width = 1279;
    s = validate_request(b.request);
    ASSERT_FALSE(s);
    EXPECT_EQ(s.error().message, "output is 1279x720 but color is 1280x720");
}

TEST(DenoiseBackendValidate, RejectsMissingAndInconsistentViews) {
    Buffers b(8, 4, true);
    DenoiseRequest r = b.request;
    r.color = {};
    Status s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("color"), std::string::npos);

    r = b.request;
    r.output = {};
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("output"), std::string::npos);

    r = b.request;
    r.albedo = {};
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("normal requires albedo"), std::string::npos);

    r = b.request;
    r.normal.pixel_stride = 8;  // smaller than an RGBA32F pixel
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("normal pixel stride 8"), std::string::npos) << s.error().message;

    r = b.request;
    r.albedo.row_stride = 16 * 8 - 4;
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("albedo row stride"), std::string::npos) << s.error().message;

    r = b.request;
    r.output = r.color;
    r.output.data = b.color.data() + 4;  // shifted by one pixel: overlaps without aliasing
    r.output.width = 7;
    r.color.width = 7;
    r.albedo.width = 7;
    r.normal.width = 7;
    r.color.row_stride = r.output.row_stride = r.albedo.row_stride = r.normal.row_stride = size_t{16} * 8;
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("output overlaps color"), std::string::npos) << s.error().message;

    r = b.request;
    r.srgb = true;
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("srgb"), std::string::npos);
    r.hdr = false;
    EXPECT_TRUE(validate_request(r));

    r = b.request;
    r.input_scale = -1.0f;
    s = validate_request(r);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("input_scale"), std::string::npos);
    r.input_scale = 0.5f;
    EXPECT_TRUE(validate_request(r));
}

TEST(DenoiseBackendQuality, ParsesNames) {
    EXPECT_EQ(*parse_denoise_quality("fast"), DenoiseQuality::kFast);
    EXPECT_EQ(*parse_denoise_quality("balanced"), DenoiseQuality::kBalanced);
    EXPECT_EQ(*parse_denoise_quality("high"), DenoiseQuality::kHigh);
    EXPECT_EQ(*parse_denoise_quality(""), DenoiseQuality::kHigh);
    auto bad = parse_denoise_quality("ultra");
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
    EXPECT_EQ(bad.error().message, "unknown denoise quality 'ultra' (available: fast, balanced, high)");
}

TEST(DenoiseBackendFactory, UnknownNameListsTheAvailableOnes) {
    DenoiseBackendOptions options;
    options.name = "x";
    auto r = create_denoise_backend(options);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
    EXPECT_EQ(r.error().message, "unknown denoiser 'x' (available: atrous, unet, oidn)");
}

TEST(DenoiseBackendFactory, CreatesAtrousAndDispatchesTheOthers) {
    DenoiseBackendOptions options;
    auto atrous = create_denoise_backend(options);
    ASSERT_TRUE(atrous) << atrous.error().message;
    EXPECT_EQ((*atrous)->name(), "atrous");
    EXPECT_GT((*atrous)->flops(1920, 1080), 0.0);

    options.quality = "bogus";
    auto bad = create_denoise_backend(options);
    ASSERT_FALSE(bad);
    EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);

    options.quality = "high";
    options.name = "unet";
    auto unet = create_denoise_backend(options);
    if (unet) {
        EXPECT_EQ((*unet)->name(), "unet");
    } else {
        EXPECT_EQ(unet.error().message.find("unknown denoiser"), std::string::npos);
    }

    const char* saved = std::getenv(kOidnLibraryEnv);
    const std::string previous = saved ? saved : "";
    setenv(kOidnLibraryEnv, "/nonexistent/libOpenImageDenoise.so.2", 1);
    options.name = "oidn";
    auto oidn = create_denoise_backend(options);
    if (saved) {
        setenv(kOidnLibraryEnv, previous.c_str(), 1);
    } else {
        unsetenv(kOidnLibraryEnv);
    }
    ASSERT_FALSE(oidn);
    EXPECT_EQ(oidn.error().code, ErrorCode::kNotFound);
    EXPECT_EQ(oidn.error().message.rfind("OIDN not available: /nonexistent/libOpenImageDenoise.so.2 not found", 0), 0u)
        << oidn.error().message;
}

}  // namespace
}  // namespace himalaya::denoise
