# Composition of a frame: raster or path-traced source, accumulation -> denoise -> display source
# -> tonemap, and the frame loop helper.
himalaya_module(renderer PUBLIC himalaya::post himalaya::sources himalaya::denoise
  PRIVATE himalaya::denoise_backends himalaya::denoise_gpu spdlog::spdlog)
