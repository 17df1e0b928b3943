# himalaya_module(<name> [DIR <folder>] [PUBLIC <libs...>] [PRIVATE <libs...>] [SHADERS <glsl...>]
#                 [SHADER_VARIANTS <name> <glsl> <defines> ...] [KHR_VARIANTS <name> <glsl> <defines> ...])
# One library per module: sources <folder>/src/*.cpp, public headers <folder>/include/himalaya/...,
# target himalaya_<name> with the alias himalaya::<name> (EXPORT_NAME <name>). PRIVATE libraries
# are link-only for consumers (static builds list them in the export; the package config finds
# them). Warnings and sanitizer flags are build-only and never exported. SHADERS are compiled and
# embedded into this library (see HimalayaShaders.cmake). The module is recorded for install.
function(himalaya_module name)
  cmake_parse_arguments(ARG "" "DIR" "PUBLIC;PRIVATE;SHADERS;SHADER_VARIANTS;KHR_VARIANTS" ${ARGN})
  if(NOT ARG_DIR)
    set(ARG_DIR "${name}")
  endif()
  set(dir "${PROJECT_SOURCE_DIR}/${ARG_DIR}")
  file(GLOB srcs CONFIGURE_DEPENDS "${dir}/src/*.cpp")
  set(tgt himalaya_${name})
  add_library(${tgt} ${srcs})
  add_library(himalaya::${name} ALIAS ${tgt})
  set_target_properties(${tgt} PROPERTIES
    EXPORT_NAME ${name} OUTPUT_NAME himalaya_${name}
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
    INSTALL_RPATH "$ORIGIN")  # shared builds: modules find each other in a relocated prefix
  target_include_directories(${tgt} PUBLIC
    $<BUILD_INTERFACE:${dir}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${tgt} PUBLIC cxx_std_20)
  target_link_libraries(${tgt} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} $<BUILD_INTERFACE:himalaya::warnings>)
  if(ARG_SHADERS)
    himalaya_embed_shaders(${tgt} ID ${name} SOURCES ${ARG_SHADERS} VARIANTS ${ARG_SHADER_VARIANTS}
      KHR_VARIANTS ${ARG_KHR_VARIANTS})
  endif()
  set_property(GLOBAL APPEND PROPERTY HIMALAYA_MODULES ${name})
  set_property(GLOBAL PROPERTY HIMALAYA_MODULE_DIR_${name} "${dir}")
endfunction()
