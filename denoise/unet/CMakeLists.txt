# OIDN-compatible UNet on the CPU (oneDNN): TZA weights, transforms, tiling. The only module that
# links oneDNN.
himalaya_module(denoise_unet DIR denoise/unet PUBLIC himalaya::denoise_core PRIVATE DNNL::dnnl Threads::Threads)
