#pragma once
// Random weights with the exact tensor names and shapes of Open Image Denoise's networks, so the
// unet backend can be tested and benchmarked without OIDN's weight files. Their output is noise:
// use them for speed and for shape checks, never to judge quality.
//
// Threading: free functions with no shared state; safe to call from any thread.
#include <himalaya/base/result.h>
#include <himalaya/denoise/unet/tza.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace himalaya::denoise {

// One 3x3 convolution of a network: tensors "<name>.weight" (out x in x 3 x 3, "oihw") and
// "<name>.bias" (out, "x").
struct UnetLayerShape {
    std::string name;
    uint32_t in_channels = 0;
    uint32_t out_channels = 0;
};

// The convolutions of OIDN's `variant` ("unet", "unet_small", "unet_large", "unet_xl") for
// `input_channels` network inputs, in PyTorch state_dict order. Any non-zero channel count is
// accepted (OIDN ships 3, 6 and 9) so that tests can build deliberately unusable tables.
// kInvalidArgument for an unknown variant (the message lists the known ones) or 0 channels.
[[nodiscard]] Result<std::vector<UnetLayerShape>> unet_layer_shapes(std::string_view variant, uint32_t input_channels);

// Writes `layers` as a TZA file (via write_tza): per layer a weight then a bias tensor, weights
// He-scaled uniform in +-sqrt(6 / (9 * in)), biases uniform in +-0.03, all from a xorshift stream
// seeded by `seed` (the same seed gives the same bytes). Errors: those of write_tza.
[[nodiscard]] Status write_unet_weights(const std::filesystem::path& path, std::span<const UnetLayerShape> layers,
                                        uint32_t seed, TzaDtype dtype = TzaDtype::kFloat16);

// Synthetic fp16 weights for OIDN's `variant` with `input_channels` of 3, 6 or 9, written to
// `path` atomically. kInvalidArgument for an unknown variant or another channel count (nothing is
// written); otherwise the errors of write_tza. UnetNetwork::load detects the file as `variant`.
[[nodiscard]] Status write_synthetic_unet_weights(const std::filesystem::path& path, std::string_view variant,
                                                  uint32_t input_channels, uint32_t seed);

}  // namespace himalaya::denoise
