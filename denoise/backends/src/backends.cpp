#include <himalaya/denoise/backends.h>

#include <himalaya/denoise/atrous_backend.h>
#include <himalaya/denoise/oidn_backend.h>
#include <himalaya/denoise/unet/unet_backend.h>

namespace himalaya::denoise {

Result<std::unique_ptr<DenoiseBackend>> create_denoise_backend(const DenoiseBackendOptions& options) {
    if (options.name == "atrous") return create_atrous_backend(options);
    if (options.name == "unet") return create_unet_backend(options);
    if (options.name == "oidn") return create_oidn_backend(options);
    return make_error(ErrorCode::kNotFound, "unknown denoiser '" + options.name + "' (available: atrous, unet, oidn)");
}

}  // namespace himalaya::denoise
