# Scenes: built-ins, glTF 2.0 (tinygltf, stb_image), SAH BVH, the GPU scene layout.
himalaya_module(scene PUBLIC himalaya::base glm::glm PRIVATE himalaya::io spdlog::spdlog $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_include_directories(himalaya_scene SYSTEM PRIVATE "${HIMALAYA_TINYGLTF_INCLUDE}" "${HIMALAYA_STB_INCLUDE}")
