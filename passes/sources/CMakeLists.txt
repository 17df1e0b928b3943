# HDR sources: the rasterized ForwardPass and the compute path tracer (PathTracerPass).
himalaya_module(sources DIR passes/sources PUBLIC himalaya::graph himalaya::scene PRIVATE spdlog::spdlog
  SHADERS "${PROJECT_SOURCE_DIR}/shaders/forward.vert" "${PROJECT_SOURCE_DIR}/shaders/forward.frag"
          "${PROJECT_SOURCE_DIR}/shaders/pathtrace.comp")
