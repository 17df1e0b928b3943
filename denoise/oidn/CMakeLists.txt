# Intel Open Image Denoise through dlopen (no link-time dependency).
himalaya_module(denoise_oidn DIR denoise/oidn PUBLIC himalaya::denoise_core PRIVATE ${CMAKE_DL_LIBS})
