# Scenes: built-ins, glTF 2.0 (tinygltf, stb_image), SAH BVH, the GPU scene layout.
himalaya_module(scene PUBLIC himalaya::base glm::glm PRIVATE himalaya::io spdlog::spdlog $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_include_directories(himalaya_scene SYSTEM PRIVATE "${HIMALAYA_TINYGLTF_INCLUDE}" "${HIMALAYA_STB_INCLUDE}")
# Where scripts/setup unpacks the CC0 assets (random scenes; HIMALAYA_ASSETS is searched first).
target_compile_definitions(himalaya_scene PRIVATE HIMALAYA_ASSETS_DIR="${HIMALAYA_DEPS_PREFIX}/share/himalaya-assets")
