#pragma once
// Which OIDN weights file a request needs, chosen the way OIDN chooses its built-in weights
// (docs/unet.md, "Weights"), and where to find it.
#include <himalaya/denoise/denoise_backend.h>

#include <filesystem>
#include <string>
#include <vector>

namespace himalaya::denoise {

// The inputs that decide the weights.
struct UnetFeatures {
    bool hdr = true;
    bool albedo = false;
    bool normal = false;
    bool clean_aux = false;

    [[nodiscard]] static UnetFeatures of(const DenoiseRequest& request);
    // Network input channels: 3, 6 or 9.
    [[nodiscard]] uint32_t channels() const { return normal ? 9u : albedo ? 6u : 3u; }
    // "hdr color + albedo + normal (clean aux)", for messages.
    [[nodiscard]] std::string describe() const;
};

// File names to try, best first, e.g. {"rt_hdr_calb_cnrm_large.tza", "rt_hdr_calb_cnrm.tza"}.
// kInvalidArgument for normal without albedo (OIDN has no such model).
[[nodiscard]] Result<std::vector<std::string>> unet_weight_candidates(const UnetFeatures& features,
                                                                      DenoiseQuality quality);

// The first candidate present in `folder`; kNotFound lists the folder and every name looked for.
[[nodiscard]] Result<std::filesystem::path> find_unet_weights(const std::filesystem::path& folder,
                                                              const UnetFeatures& features, DenoiseQuality quality);

// Where weights are looked for when none are given (docs/training.md, "Shipped weights"), in
// order: $HIMALAYA_WEIGHTS (a .tza file or a folder); "weights" next to the running executable;
// "../share/himalaya/weights" from it (an install tree); the install tree and the source tree
// this library was built from. Every entry is listed, whether it exists or not.
[[nodiscard]] std::vector<std::filesystem::path> default_weight_locations();

// The first of default_weight_locations() that exists; kNotFound lists the places looked in, or
// names HIMALAYA_WEIGHTS when it is set to a path that does not exist (no silent fallback).
[[nodiscard]] Result<std::filesystem::path> find_default_weights();

// The weights file a request with `features` would use given the --weights value `weights` (a
// file, a folder, or empty for the default locations), for messages before any denoise runs.
[[nodiscard]] Result<std::filesystem::path> resolve_unet_weights(const std::string& weights,
                                                                 const UnetFeatures& features, DenoiseQuality quality);

}  // namespace himalaya::denoise
