#pragma once
// Every denoiser backend of this project by name: "atrous", "unet", "oidn". Linking this module
// (himalaya::denoise_backends) links all three; a host that wants one links only that module and
// passes its create_*_backend as DenoiserOptions::backend_factory.
#include <himalaya/denoise/denoise_backend.h>

namespace himalaya::denoise {

// Creates the backend named in options.name; kNotFound for an unknown name or a backend that is
// unavailable here (e.g. OIDN not installed, unet without weights), with a message that says why.
[[nodiscard]] Result<std::unique_ptr<DenoiseBackend>> create_denoise_backend(const DenoiseBackendOptions& options);

}  // namespace himalaya::denoise
