# The asynchronous Denoiser: state machine, worker thread, staging buffers, timeline, graph passes.
himalaya_module(denoise PUBLIC himalaya::denoise_core himalaya::graph PRIVATE spdlog::spdlog Threads::Threads)
add_subdirectory(core)
add_subdirectory(atrous)
add_subdirectory(unet)
add_subdirectory(oidn)
add_subdirectory(gpu)
add_subdirectory(backends)
