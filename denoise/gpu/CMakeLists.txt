# The OIDN UNet on the GPU (Vulkan compute), portable path: shared-memory tiled convolutions with
# pooling, upsampling, concatenation and the output transform fused; autoexposure on the GPU.
set(_unet_shaders unet_conv.comp unet_input.comp unet_exposure_bins.comp unet_exposure.comp)
list(TRANSFORM _unet_shaders PREPEND "${PROJECT_SOURCE_DIR}/shaders/")
himalaya_module(denoise_gpu DIR denoise/gpu PUBLIC himalaya::denoise himalaya::denoise_unet himalaya::graph PRIVATE spdlog::spdlog
  SHADERS ${_unet_shaders})
