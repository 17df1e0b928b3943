# Edge-avoiding à-trous wavelet filter on the CPU (no weights).
himalaya_module(denoise_atrous DIR denoise/atrous PUBLIC himalaya::denoise_core PRIVATE Threads::Threads)
