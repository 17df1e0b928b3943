# Every dependency comes from a Debian package (ARCHITECTURE.md §5). VMA comes from the private
# prefix that scripts/setup fills.
find_package(Vulkan REQUIRED)
find_package(Threads REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(glm REQUIRED CONFIG)
find_package(fmt REQUIRED CONFIG)
find_package(spdlog REQUIRED CONFIG)
# Debian's dnnl-config.cmake insists on OpenCL (its GPU runtime); we use only the CPU engine, so
# the library is imported directly.
find_library(HIMALAYA_DNNL_LIB NAMES dnnl REQUIRED)
find_path(HIMALAYA_DNNL_INCLUDE NAMES oneapi/dnnl/dnnl.hpp REQUIRED)
add_library(DNNL::dnnl UNKNOWN IMPORTED GLOBAL)
set_target_properties(DNNL::dnnl PROPERTIES IMPORTED_LOCATION "${HIMALAYA_DNNL_LIB}"
  INTERFACE_INCLUDE_DIRECTORIES "${HIMALAYA_DNNL_INCLUDE}")

find_path(HIMALAYA_VMA_INCLUDE NAMES vk_mem_alloc.h
  PATHS "${HIMALAYA_DEPS_PREFIX}/usr/include" NO_DEFAULT_PATH)
if(NOT HIMALAYA_VMA_INCLUDE)
  find_path(HIMALAYA_VMA_INCLUDE NAMES vk_mem_alloc.h)
endif()
if(NOT HIMALAYA_VMA_INCLUDE)
  message(FATAL_ERROR "vk_mem_alloc.h not found: run scripts/setup first "
                      "(looked in ${HIMALAYA_DEPS_PREFIX}/usr/include)")
endif()

find_path(HIMALAYA_TINYGLTF_INCLUDE NAMES tiny_gltf.h REQUIRED)
find_path(HIMALAYA_STB_INCLUDE NAMES stb_image.h PATH_SUFFIXES stb REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)

# Optional: OpenColorIO display transforms (himalaya::ocio, `--ocio-*`); everything else builds
# without it. Debian's libopencolorio-dev puts its package config straight into /usr/share/cmake.
find_package(OpenColorIO 2.1 CONFIG QUIET PATHS /usr/share/cmake)
if(TARGET OpenColorIO::OpenColorIO)
  # From /usr/share/cmake that config computes its prefix as "/" (include dir /include): point the
  # target at the headers where they are.
  get_target_property(_ocio_inc OpenColorIO::OpenColorIO INTERFACE_INCLUDE_DIRECTORIES)
  foreach(_d IN LISTS _ocio_inc)
    if(NOT EXISTS "${_d}")
      find_path(HIMALAYA_OCIO_INCLUDE NAMES OpenColorIO/OpenColorIO.h REQUIRED)
      set_target_properties(OpenColorIO::OpenColorIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES
                                                               "${HIMALAYA_OCIO_INCLUDE}")
      break()
    endif()
  endforeach()
  message(STATUS "OpenColorIO ${OpenColorIO_VERSION}: himalaya::ocio enabled")
else()
  message(STATUS "OpenColorIO not found: himalaya::ocio and the --ocio-* flags are disabled")
endif()

find_program(HIMALAYA_GLSLC glslc REQUIRED)
find_program(HIMALAYA_SPIRV_VAL spirv-val REQUIRED)
# Debian trixie's glslang and spirv-tools (scripts/setup; run through trixie's loader): the shaders
# that need GL_KHR_cooperative_matrix (the GPU UNet's KHR build).
find_program(HIMALAYA_TRIXIE_RUN trixie-run PATHS "${HIMALAYA_DEPS_PREFIX}/bin" NO_DEFAULT_PATH)
if(NOT HIMALAYA_TRIXIE_RUN)
  message(FATAL_ERROR "trixie-run not found: run scripts/setup first "
                      "(looked in ${HIMALAYA_DEPS_PREFIX}/bin; it brings trixie's glslang and spirv-tools)")
endif()
# The command-line tool and viewer only (HIMALAYA_BUILD_APP).
if(HIMALAYA_BUILD_APP)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(glfw3 CONFIG QUIET)
  find_path(HIMALAYA_IMGUI_INCLUDE NAMES imgui.h PATH_SUFFIXES imgui)
  find_library(HIMALAYA_IMGUI_LIB NAMES imgui)
endif()
