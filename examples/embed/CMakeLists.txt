# A host renderer that embeds Himalaya from its *installed* package (docs/integration.md):
#   cmake -S examples/embed -B build/embed -DCMAKE_PREFIX_PATH=<himalaya install prefix>
#   cmake --build build/embed && build/embed/himalaya_embed out.png
cmake_minimum_required(VERSION 3.25)
project(himalaya_embed LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# Only the modules this host uses: tonemapping, the asynchronous denoiser with the à-trous backend,
# and PNG output. No oneDNN, OpenEXR or tinygltf is linked.
# -DHIMALAYA_SOURCE_DIR=<checkout> builds Himalaya inside this project with add_subdirectory instead
# (then its tests, CLI and viewer are off by default: no CLI11, GLFW or Dear ImGui needed).
if(HIMALAYA_SOURCE_DIR)
  add_subdirectory("${HIMALAYA_SOURCE_DIR}" himalaya)
else()
  find_package(himalaya 0.1 CONFIG REQUIRED COMPONENTS post denoise denoise_atrous io)
endif()

add_executable(himalaya_embed main.cpp)
target_link_libraries(himalaya_embed PRIVATE himalaya::post himalaya::denoise himalaya::denoise_atrous himalaya::io)
