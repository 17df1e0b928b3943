#include <himalaya/denoise/unet/unet_synthetic.h>

#include <array>
#include <cmath>

namespace himalaya::denoise {
namespace {

// UNet (unet, unet_small) from OIDN's channel parameters ec1..ec5, dc4, dc3, dc2a, dc2b, dc1a, dc1b.
std::vector<UnetLayerShape> unet_layers(const std::array<uint32_t, 11>& p, uint32_t ic) {
    return {{"enc_conv0", ic, p[0]},     {"enc_conv1", p[0], p[0]},
            {"enc_conv2", p[0], p[1]},   {"enc_conv3", p[1], p[2]},
            {"enc_conv4", p[2], p[3]},   {"enc_conv5a", p[3], p[4]},
            {"enc_conv5b", p[4], p[4]},  {"dec_conv4a", p[4] + p[2], p[5]},
            {"dec_conv4b", p[5], p[5]},  {"dec_conv3a", p[5] + p[1], p[6]},
            {"dec_conv3b", p[6], p[6]},  {"dec_conv2a", p[6] + p[0], p[7]},
            {"dec_conv2b", p[7], p[8]},  {"dec_conv1a", p[8] + ic, p[9]},
            {"dec_conv1b", p[9], p[10]}, {"dec_conv0", p[10], 3}};
}

// UNetLarge (unet_large, unet_xl) from ec1..ec5, dc4, dc3, dc2, dc1.
std::vector<UnetLayerShape> large_layers(const std::array<uint32_t, 9>& p, uint32_t ic) {
    return {{"enc_conv1a", ic, p[0]},
            {"enc_conv1b", p[0], p[0]},
            {"enc_conv2a", p[0], p[1]},
            {"enc_conv2b", p[1], p[1]},
            {"enc_conv3a", p[1], p[2]},
            {"enc_conv3b", p[2], p[2]},
            {"enc_conv4a", p[2], p[3]},
            {"enc_conv4b", p[3], p[3]},
            {"enc_conv5a", p[3], p[4]},
            {"enc_conv5b", p[4], p[4]},
            {"dec_conv4a", p[4] + p[2], p[5]},
            {"dec_conv4b", p[5], p[5]},
            {"dec_conv3a", p[5] + p[1], p[6]},
            {"dec_conv3b", p[6], p[6]},
            {"dec_conv2a", p[6] + p[0], p[7]},
            {"dec_conv2b", p[7], p[7]},
            {"dec_conv1a", p[7] + ic, p[8]},
            {"dec_conv1b", p[8], p[8]},
            {"dec_conv1c", p[8], 3}};
}

}  // namespace

Result<std::vector<UnetLayerShape>> unet_layer_shapes(std::string_view variant, uint32_t input_channels) {
    if (input_channels == 0) {
        return make_error(ErrorCode::kInvalidArgument, "unet weights: a network needs at least one input channel");
    }
    if (variant == "unet") return unet_layers({32, 48, 64, 80, 96, 112, 96, 64, 64, 64, 32}, input_channels);
    if (variant == "unet_small") return unet_layers({32, 32, 32, 32, 32, 64, 64, 64, 32, 32, 32}, input_channels);
    if (variant == "unet_large") return large_layers({64, 96, 128, 192, 256, 192, 128, 96, 64}, input_channels);
    if (variant == "unet_xl") return large_layers({96, 128, 192, 256, 384, 256, 192, 128, 96}, input_channels);
    return make_error(ErrorCode::kInvalidArgument, "unet weights: unknown network '" + std::string(variant) +
                                                       "' (expected unet, unet_small, unet_large or unet_xl)");
}

Status write_unet_weights(const std::filesystem::path& path, std::span<const UnetLayerShape> layers, uint32_t seed,
                          TzaDtype dtype) {
    uint64_t state = 0x9E3779B97F4A7C15ull * (uint64_t(seed) + 1);
    auto next = [&] {  // uniform in [-1, 1)
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        return float(state >> 40) * (2.0f / 16777216.0f) - 1.0f;
    };
    std::vector<std::vector<float>> storage;
    std::vector<TzaWriteTensor> tensors;
    storage.reserve(layers.size() * 2);  // the tensors' spans point into it: no reallocation
    for (const UnetLayerShape& l : layers) {
        const float limit = std::sqrt(6.0f / (9.0f * float(l.in_channels)));
        storage.emplace_back(size_t(l.out_channels) * l.in_channels * 9);
        for (float& v : storage.back()) v = limit * next();
        tensors.push_back({l.name + ".weight", {l.out_channels, l.in_channels, 3, 3}, "oihw", dtype, storage.back()});
        storage.emplace_back(l.out_channels);
        for (float& v : storage.back()) v = 0.03f * next();
        tensors.push_back({l.name + ".bias", {l.out_channels}, "x", dtype, storage.back()});
    }
    return write_tza(path, tensors);
}

Status write_synthetic_unet_weights(const std::filesystem::path& path, std::string_view variant,
                                    uint32_t input_channels, uint32_t seed) {
    if (input_channels != 3 && input_channels != 6 && input_channels != 9) {
        return make_error(ErrorCode::kInvalidArgument,
                          "unet weights: " + std::to_string(input_channels) +
                              " input channels (expected 3 color, 6 + albedo or 9 + albedo + normal)");
    }
    auto layers = unet_layer_shapes(variant, input_channels);
    if (!layers) return layers.error();
    return write_unet_weights(path, *layers, seed, TzaDtype::kFloat16);
}

}  // namespace himalaya::denoise
