# The denoiser backend interface (host image views, requests, cancellation): no Vulkan.
himalaya_module(denoise_core DIR denoise/core PUBLIC himalaya::base)
