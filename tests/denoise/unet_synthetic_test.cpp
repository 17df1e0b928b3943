// Synthetic UNet weights: every OIDN network and input count loads, is detected as itself and
// denoises; bad variants and channel counts are refused.
#include <himalaya/base/host_image.h>
#include <himalaya/denoise/unet/unet_backend.h>
#include <himalaya/denoise/unet/unet_network.h>
#include <himalaya/denoise/unet/unet_synthetic.h>

#include "support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace himalaya::denoise {
using namespace himalaya::base;  // NOLINT(google-build-using-namespace): test code
namespace {

struct Planes {
    uint32_t width, height;
    std::vector<float> color, albedo, normal, output;

    Planes(uint32_t w, uint32_t h)
        : width(w),
          height(h),
          color(size_t(w) * h * 3),
          albedo(color.size()),
          normal(color.size()),
          output(color.size(), -1.0f) {
        for (size_t i = 0; i < color.size(); ++i) {
            color[i] = 0.5f + 0.4f * std::sin(0.37f * float(i));
            albedo[i] = 0.5f + 0.3f * std::cos(0.11f * float(i));
            normal[i] = std::sin(0.05f * float(i));
        }
    }
    HostImageView view(std::vector<float>& v) {
        HostImageView view;
        view.data = v.data();
        view.format = PixelFormat::kFloat3;
        view.width = width;
        view.height = height;
        return view;
    }
};

std::vector<char> bytes_of(const std::filesystem::path& path) {
    std::ifstream f(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

TEST(UnetSynthetic, EveryVariantLoadsAndDenoises) {
    const auto dir = test::output_dir();
    for (const char* variant : {"unet", "unet_small", "unet_large", "unet_xl"}) {
        for (const uint32_t channels : {3u, 6u, 9u}) {
            SCOPED_TRACE(std::string(variant) + " " + std::to_string(channels));
            const auto path = dir / (std::string(variant) + "_" + std::to_string(channels) + ".tza");
            const Status written = write_synthetic_unet_weights(path, variant, channels, 7);
            ASSERT_TRUE(written) << written.error().message;

            auto net = UnetNetwork::load(path);
            ASSERT_TRUE(net) << net.error().message;
            EXPECT_EQ(net->model_name(), variant);
            EXPECT_EQ(net->input_channels(), channels);

            DenoiseBackendOptions options;
            options.name = "unet";
            options.weights = path.string();
            options.threads = 2;
            auto backend = create_unet_backend(options);
            ASSERT_TRUE(backend) << backend.error().message;
            Planes planes(37, 29);
            DenoiseRequest request;
            request.color = planes.view(planes.color);
            request.output = planes.view(planes.output);
            if (channels >= 6) request.albedo = planes.view(planes.albedo);
            if (channels == 9) request.normal = planes.view(planes.normal);
            const Status status = (*backend)->denoise(request, {});
            ASSERT_TRUE(status) << status.error().message;
            EXPECT_GT((*backend)->flops(37, 29), 0.0);
            for (const float v : planes.output) ASSERT_TRUE(std::isfinite(v));
        }
    }
}

TEST(UnetSynthetic, SameSeedSameBytes) {
    const auto dir = test::output_dir();
    ASSERT_TRUE(write_synthetic_unet_weights(dir / "a.tza", "unet_small", 9, 3));
    ASSERT_TRUE(write_synthetic_unet_weights(dir / "b.tza", "unet_small", 9, 3));
    ASSERT_TRUE(write_synthetic_unet_weights(dir / "c.tza", "unet_small", 9, 4));
    EXPECT_EQ(bytes_of(dir / "a.tza"), bytes_of(dir / "b.tza"));
    EXPECT_NE(bytes_of(dir / "a.tza"), bytes_of(dir / "c.tza"));
}

TEST(UnetSynthetic, RejectsUnknownVariantAndChannelCount) {
    const auto dir = test::output_dir();
    const Status unknown = write_synthetic_unet_weights(dir / "w.tza", "unet_huge", 9, 1);
    ASSERT_FALSE(unknown);
    EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(unknown.error().message.find("unet_huge"), std::string::npos) << unknown.error().message;
    EXPECT_NE(unknown.error().message.find("unet_xl"), std::string::npos) << unknown.error().message;

    const Status channels = write_synthetic_unet_weights(dir / "w.tza", "unet", 4, 1);
    ASSERT_FALSE(channels);
    EXPECT_EQ(channels.error().code, ErrorCode::kInvalidArgument);
    EXPECT_NE(channels.error().message.find("4 input channels"), std::string::npos) << channels.error().message;
    EXPECT_FALSE(std::filesystem::exists(dir / "w.tza"));

    auto shapes = unet_layer_shapes("", 9);
    ASSERT_FALSE(shapes);
    EXPECT_EQ(shapes.error().code, ErrorCode::kInvalidArgument);
    auto zero = unet_layer_shapes("unet", 0);
    ASSERT_FALSE(zero);
    EXPECT_EQ(zero.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace himalaya::denoise
