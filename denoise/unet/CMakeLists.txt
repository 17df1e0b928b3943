# OIDN-compatible UNet on the CPU (oneDNN): TZA weights, transforms, tiling. The only module that
# links oneDNN.
himalaya_module(denoise_unet DIR denoise/unet PUBLIC himalaya::denoise_core PRIVATE DNNL::dnnl Threads::Threads)
# The shipped weights (weights/, docs/training.md): found without --weights in the install tree or,
# for a build that is not installed, in the source tree.
target_compile_definitions(himalaya_denoise_unet PRIVATE
  HIMALAYA_WEIGHTS_INSTALL_DIR="${CMAKE_INSTALL_FULL_DATADIR}/himalaya/weights"
  HIMALAYA_WEIGHTS_SOURCE_DIR="${PROJECT_SOURCE_DIR}/weights")
