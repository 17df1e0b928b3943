# Post-processing passes: TonemappingPass (graphics and compute paths, display transforms, automatic
# exposure), offscreen tonemapping.
himalaya_module(post DIR passes/post PUBLIC himalaya::graph PRIVATE spdlog::spdlog
  SHADERS "${PROJECT_SOURCE_DIR}/shaders/fullscreen.vert" "${PROJECT_SOURCE_DIR}/shaders/tonemapping.frag"
          "${PROJECT_SOURCE_DIR}/shaders/tonemapping.comp" "${PROJECT_SOURCE_DIR}/shaders/tonemapping_rgba16.comp"
          "${PROJECT_SOURCE_DIR}/shaders/tonemapping_rgba16f.comp" "${PROJECT_SOURCE_DIR}/shaders/exposure_histogram.comp"
          "${PROJECT_SOURCE_DIR}/shaders/exposure_adapt.comp")
