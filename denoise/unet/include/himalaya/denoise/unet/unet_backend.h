#pragma once
// Backend "unet": the Open Image Denoise-compatible UNet on the CPU (oneDNN), see docs/unet.md.
#include <himalaya/denoise/denoise_backend.h>

namespace himalaya::denoise {

// Loads the weights named by options.weights (a .tza file, or a folder of OIDN weight files chosen
// by inputs and quality), or HIMALAYA_WEIGHTS when empty. kNotFound names what was looked for.
// The network is built lazily for the first request's inputs (3/6/9 channels).
[[nodiscard]] Result<std::unique_ptr<DenoiseBackend>> create_unet_backend(const DenoiseBackendOptions& options);

}  // namespace himalaya::denoise
