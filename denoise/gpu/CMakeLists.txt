# The OIDN UNet on the GPU (Vulkan compute), portable path: shared-memory tiled convolutions with
# pooling, upsampling, concatenation and the output transform fused; autoexposure on the GPU.
# The atrous filter on the GPU (Vulkan compute, the CPU backend's filter tap for tap; autoexposure
# through the UNet's two exposure shaders).
set(_unet_shaders unet_conv.comp unet_input.comp unet_exposure_bins.comp unet_exposure.comp)
set(_atrous_shaders atrous_load.comp atrous_demodulate.comp atrous_fireflies.comp atrous_variance.comp atrous_pass.comp
  atrous_output.comp)
set(_gpu_shaders ${_unet_shaders} ${_atrous_shaders})
list(TRANSFORM _gpu_shaders PREPEND "${PROJECT_SOURCE_DIR}/shaders/")
himalaya_module(denoise_gpu DIR denoise/gpu
  PUBLIC himalaya::denoise himalaya::denoise_unet himalaya::denoise_atrous himalaya::graph PRIVATE spdlog::spdlog
  SHADERS ${_gpu_shaders})
