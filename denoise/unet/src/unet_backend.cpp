#include <himalaya/denoise/unet/unet_backend.h>

#include <himalaya/denoise/unet/unet_denoiser.h>

namespace himalaya::denoise {

Result<std::unique_ptr<DenoiseBackend>> create_unet_backend(const DenoiseBackendOptions& options) {
    HIMALAYA_TRY(validate_backend_options(options));
    UnetDenoiserOptions unet;
    unet.weights = options.weights;
    if (unet.weights.empty()) {
        auto found = find_default_weights();  // HIMALAYA_WEIGHTS, then the shipped weights
        if (!found) return found.error();
        unet.weights = *found;
    }
    auto quality = parse_denoise_quality(options.quality);
    if (!quality) return quality.error();
    unet.quality = *quality;
    unet.threads = options.threads;
    unet.max_memory_mb = options.max_memory_mb;
    auto denoiser = UnetDenoiser::create(std::move(unet));
    if (!denoiser) return denoiser.error();
    return std::unique_ptr<DenoiseBackend>(std::move(*denoiser));
}

}  // namespace himalaya::denoise
