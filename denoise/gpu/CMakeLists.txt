# The OIDN UNet on the GPU (Vulkan compute): shared-memory tiled convolutions (portable) or
# cooperative-matrix ones (fast path, VK_NV_ or VK_KHR_cooperative_matrix; its emulated build runs on
# lavapipe)
# with pooling, upsampling, concatenation and the output transform fused; autoexposure on the GPU.
# The atrous filter on the GPU (Vulkan compute, the CPU backend's filter tap for tap; autoexposure
# through the UNet's two exposure shaders).
set(_unet_shaders unet_conv.comp unet_input.comp unet_exposure_bins.comp unet_exposure.comp)
set(_atrous_shaders atrous_load.comp atrous_demodulate.comp atrous_fireflies.comp atrous_variance.comp atrous_pass.comp
  atrous_output.comp)
set(_gpu_shaders ${_unet_shaders} ${_atrous_shaders})
list(TRANSFORM _gpu_shaders PREPEND "${PROJECT_SOURCE_DIR}/shaders/")
# Fast-path variants: rows per subgroup (2, 4) x N-blocks per workgroup (1, 2) x fp32 or fp16
# accumulators (suffix _h) x register prefetch of the next chunk (suffix _p), each built for the
# layers without the sub-pixel decomposition (unet_conv_cm_*) and for those with it
# (unet_conv_cmsub_*, CM_SUBPIXEL=1); real (NV: glslc; KHR: unet_conv_ck*, trixie's glslang) and
# emulated (unet_conv_em*).
set(_unet_cm_variants)
set(_unet_khr_variants)  # VK_KHR_cooperative_matrix builds (trixie's glslang, HimalayaShaders.cmake)
foreach(_rows 2 4)
  foreach(_nf 1 2)
    foreach(_acc 0 1)
      foreach(_pf 0 1)
        set(_suffix "")
        if(_acc)
          set(_suffix "_h")
        endif()
        if(_pf)
          set(_suffix "${_suffix}_p")
        endif()
        set(_shape "r${_rows}_n${_nf}${_suffix}")
        set(_defs "CM_ROWS=${_rows},CM_NF=${_nf},CM_ACC16=${_acc},CM_PREFETCH=${_pf}")
        foreach(_sub 0 1)
          set(_s "")
          if(_sub)
            set(_s "sub")
          endif()
          set(_src "${PROJECT_SOURCE_DIR}/shaders/unet_conv_cm.comp")
          list(APPEND _unet_cm_variants
            unet_conv_cm${_s}_${_shape}.comp "${_src}" "CM_EMULATE=0,CM_SUBPIXEL=${_sub},${_defs}"
            unet_conv_em${_s}_${_shape}.comp "${_src}" "CM_EMULATE=1,CM_SUBPIXEL=${_sub},${_defs}")
          list(APPEND _unet_khr_variants
            unet_conv_ck${_s}_${_shape}.comp "${_src}" "CM_EMULATE=0,CM_KHR=1,CM_SUBPIXEL=${_sub},${_defs}")
        endforeach()
      endforeach()
    endforeach()
  endforeach()
endforeach()
# The cooperative-matrix throughput probe (measure_coopmat_peak): NV and KHR, fp32 and fp16
# accumulators, 2 and 8 independent chains per subgroup.
foreach(_acc 0 1)
  foreach(_chains 2 8)
    set(_defs "CM_EMULATE=0,CM_ACC16=${_acc},PEAK_CHAINS=${_chains}")
    list(APPEND _unet_cm_variants
      coopmat_peak_nv_a${_acc}_c${_chains}.comp "${PROJECT_SOURCE_DIR}/shaders/coopmat_peak.comp" "${_defs}")
    list(APPEND _unet_khr_variants
      coopmat_peak_khr_a${_acc}_c${_chains}.comp "${PROJECT_SOURCE_DIR}/shaders/coopmat_peak.comp" "CM_KHR=1,${_defs}")
  endforeach()
endforeach()
# Sampled-image inputs (GpuUnetImage::image): the three shaders that read the caller's inputs.
list(APPEND _unet_cm_variants
  unet_input_img.comp "${PROJECT_SOURCE_DIR}/shaders/unet_input.comp" "UNET_IMAGE_INPUTS=1"
  unet_exposure_bins_img.comp "${PROJECT_SOURCE_DIR}/shaders/unet_exposure_bins.comp" "UNET_IMAGE_INPUTS=1"
  atrous_load_img.comp "${PROJECT_SOURCE_DIR}/shaders/atrous_load.comp" "UNET_IMAGE_INPUTS=1")
# The last à-trous pass, writing the caller's image (the output step folded in).
list(APPEND _unet_cm_variants
  atrous_pass_final.comp "${PROJECT_SOURCE_DIR}/shaders/atrous_pass.comp" "ATROUS_FINAL=1")
himalaya_module(denoise_gpu DIR denoise/gpu
  PUBLIC himalaya::denoise himalaya::denoise_unet himalaya::denoise_atrous himalaya::graph PRIVATE spdlog::spdlog
  SHADERS ${_gpu_shaders} SHADER_VARIANTS ${_unet_cm_variants} KHR_VARIANTS ${_unet_khr_variants})
