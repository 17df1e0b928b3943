# The `himalaya` command-line tool and viewer, thin on top of the modules.
file(GLOB HIMALAYA_APP_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_executable(himalaya ${HIMALAYA_APP_SOURCES})
target_include_directories(himalaya PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(himalaya PRIVATE himalaya::renderer himalaya::io himalaya::denoise_backends
  himalaya::denoise_unet himalaya::denoise_gpu himalaya::warnings CLI11::CLI11 spdlog::spdlog fmt::fmt Threads::Threads
  nlohmann_json::nlohmann_json)
if(TARGET himalaya::ocio)
  target_link_libraries(himalaya PRIVATE himalaya::ocio)
  target_compile_definitions(himalaya PRIVATE HIMALAYA_HAS_OCIO=1)
endif()
himalaya_embed_shaders(himalaya ID app SOURCES "${PROJECT_SOURCE_DIR}/shaders/bandwidth_copy.comp")

# The viewer (`himalaya view`): GLFW + Dear ImGui. Debian's static libimgui.a carries the GLFW and
# Vulkan backends and is built against Debian's libstb (font packing). Without them the command
# exists and says so.
if(TARGET glfw AND HIMALAYA_IMGUI_INCLUDE AND HIMALAYA_IMGUI_LIB)
  target_include_directories(himalaya SYSTEM PRIVATE "${HIMALAYA_IMGUI_INCLUDE}")
  find_library(HIMALAYA_STB_LIB NAMES stb)
  target_link_libraries(himalaya PRIVATE glfw "${HIMALAYA_IMGUI_LIB}" $<$<BOOL:${HIMALAYA_STB_LIB}>:${HIMALAYA_STB_LIB}>)
  target_compile_definitions(himalaya PRIVATE HIMALAYA_HAS_VIEWER=1)
else()
  message(STATUS "himalaya: GLFW or Dear ImGui not found; `himalaya view` is disabled")
  set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/src/viewer.cpp" PROPERTIES HEADER_FILE_ONLY ON)
endif()
if(TARGET himalaya_asan_keep_loaded)
  target_link_libraries(himalaya PRIVATE himalaya_asan_keep_loaded)
endif()
