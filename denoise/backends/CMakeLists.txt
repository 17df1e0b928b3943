# Every backend by name (create_denoise_backend): links atrous, unet and oidn.
himalaya_module(denoise_backends DIR denoise/backends PUBLIC himalaya::denoise_core
  PRIVATE himalaya::denoise_atrous himalaya::denoise_unet himalaya::denoise_oidn)
