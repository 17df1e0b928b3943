# himalaya_embed_shaders(<target> ID <id> SOURCES <glsl files...> [INCLUDE_DIRS <dirs...>]
#                        [VARIANTS <name> <glsl file> <NAME=VALUE,...> ...]
#                        [KHR_VARIANTS <name> <glsl file> <NAME=VALUE,...> ...])
# VARIANTS: triples; the file is compiled once more per triple with those -D definitions and
# embedded as <name> (e.g. unet_conv_cm_r4_n2.comp). KHR_VARIANTS: the same with Debian trixie's
# glslangValidator, spirv-opt -O and spirv-val (GL_KHR_cooperative_matrix, which bookworm's glslc
# cannot compile), which scripts/setup brings (HIMALAYA_TRIXIE_RUN, required).
# Compiles each GLSL file with glslc (include dependencies tracked through depfiles), validates the
# SPIR-V with spirv-val, and adds to <target> (privately) a registry that maps the file name (e.g.
# "tonemapping.frag") to its embedded words: `himalaya::shaders_<id>::find(name)`, declared in the
# generated header <himalaya/shaders_<id>.h>. Each module embeds only its own shaders, inside its
# own library, so nothing shader-related is exported. No .spv file is ever committed.
# SPIR-V 1.5 (valid on any Vulkan 1.3 device): glslc's default 1.6 declares every compute
# workgroup size with LocalSizeId, which needs the maintenance4 feature — a host that did not
# enable it would get validation errors (examples/embed's device does not).
# Appends "<name>|<glsl>|<defines><tail>" to the list `out` for each <name> <glsl> <defines> triple.
function(_himalaya_variant_builds out tail)
  set(result ${${out}})
  set(words ${ARGN})
  list(LENGTH words count)
  if(count GREATER 0)
    math(EXPR last "${count} - 1")
    foreach(i RANGE 0 ${last} 3)
      math(EXPR i1 "${i} + 1")
      math(EXPR i2 "${i} + 2")
      list(GET words ${i} vname)
      list(GET words ${i1} vsrc)
      list(GET words ${i2} vdefs)
      list(APPEND result "${vname}|${vsrc}|${vdefs}${tail}")
    endforeach()
  endif()
  set(${out} ${result} PARENT_SCOPE)
endfunction()

function(himalaya_embed_shaders target)
  cmake_parse_arguments(ARG "" "ID" "SOURCES;INCLUDE_DIRS;VARIANTS;KHR_VARIANTS" ${ARGN})
  if(NOT ARG_INCLUDE_DIRS)
    set(ARG_INCLUDE_DIRS "${PROJECT_SOURCE_DIR}/shaders")
  endif()
  set(out_dir "${CMAKE_CURRENT_BINARY_DIR}/spirv_${ARG_ID}")
  file(MAKE_DIRECTORY "${out_dir}")
  set(include_flags)
  foreach(dir IN LISTS ARG_INCLUDE_DIRS)
    list(APPEND include_flags "-I${dir}")
  endforeach()
  set(incs)
  set(entries "")
  set(index 0)
  set(builds)
  foreach(src IN LISTS ARG_SOURCES)
    get_filename_component(name "${src}" NAME)
    list(APPEND builds "${name}|${src}|")
  endforeach()
  _himalaya_variant_builds(builds "" ${ARG_VARIANTS})
  _himalaya_variant_builds(builds "|khr" ${ARG_KHR_VARIANTS})
  foreach(build IN LISTS builds)
    string(REPLACE "|" ";" parts "${build}")
    list(GET parts 0 name)
    list(GET parts 1 src)
    list(LENGTH parts nparts)
    set(defines)
    if(nparts GREATER 2)
      list(GET parts 2 defs)
      string(REPLACE "," ";" defs "${defs}")
      foreach(d IN LISTS defs)
        list(APPEND defines "-D${d}")
      endforeach()
    endif()
    get_filename_component(abs "${src}" ABSOLUTE)
    set(spv "${out_dir}/${name}.spv")
    set(inc "${out_dir}/${name}.inc")
    if(nparts GREATER 3)  # a KHR variant: trixie's tools, then the words as text for the registry
      # The raw SPIR-V is the first output: glslang's depfile names it.
      add_custom_command(
        OUTPUT "${spv}.raw" "${spv}" "${inc}"
        COMMAND "${HIMALAYA_TRIXIE_RUN}" glslangValidator --target-env vulkan1.3 --target-env spirv1.5 -V
                --P "#extension GL_GOOGLE_include_directive : require" ${include_flags} ${defines} --depfile "${spv}.d" -o "${spv}.raw" "${abs}"
        COMMAND "${HIMALAYA_TRIXIE_RUN}" spirv-opt --target-env=vulkan1.3 -O "${spv}.raw" -o "${spv}"
        COMMAND "${HIMALAYA_TRIXIE_RUN}" spirv-val --target-env vulkan1.3 "${spv}"
        COMMAND "${CMAKE_COMMAND}" -DSPV=${spv} -DINC=${inc} -P "${PROJECT_SOURCE_DIR}/cmake/spirv_words.cmake"
        DEPENDS "${abs}" "${PROJECT_SOURCE_DIR}/cmake/spirv_words.cmake"
        DEPFILE "${spv}.d"
        COMMENT "glslang (trixie) + spirv-opt + spirv-val ${name}"
        VERBATIM)
      list(APPEND incs "${inc}")
      string(APPEND entries "constexpr uint32_t k${index}[] = {\n#include \"${inc}\"\n};\n")
      string(APPEND table "    {\"${name}\", {k${index}, sizeof(k${index}) / sizeof(uint32_t)}},\n")
      math(EXPR index "${index} + 1")
      continue()
    endif()
    add_custom_command(
      OUTPUT "${spv}"
      COMMAND "${HIMALAYA_GLSLC}" --target-env=vulkan1.3 --target-spv=spv1.5 -O -Werror ${include_flags} ${defines}
              -MD -MF "${spv}.d" -o "${spv}" "${abs}"
      COMMAND "${HIMALAYA_SPIRV_VAL}" --target-env vulkan1.3 "${spv}"
      DEPENDS "${abs}"
      DEPFILE "${spv}.d"
      COMMENT "glslc + spirv-val ${name}"
      VERBATIM)
    add_custom_command(
      OUTPUT "${inc}"
      COMMAND "${HIMALAYA_GLSLC}" --target-env=vulkan1.3 --target-spv=spv1.5 -O ${include_flags} ${defines} -mfmt=num
              -MD -MF "${inc}.d" -o "${inc}" "${abs}"
      DEPENDS "${abs}" "${spv}"
      DEPFILE "${inc}.d"
      COMMENT "embed ${name}"
      VERBATIM)
    list(APPEND incs "${inc}")
    string(APPEND entries "constexpr uint32_t k${index}[] = {\n#include \"${inc}\"\n};\n")
    string(APPEND table "    {\"${name}\", {k${index}, sizeof(k${index}) / sizeof(uint32_t)}},\n")
    math(EXPR index "${index} + 1")
  endforeach()
  set(gen_include "${CMAKE_CURRENT_BINARY_DIR}/shaders_include")
  file(GENERATE OUTPUT "${gen_include}/himalaya/shaders_${ARG_ID}.h" CONTENT
"#pragma once
// Generated by HimalayaShaders.cmake: embedded SPIR-V of this module's shaders.
#include <cstdint>
#include <span>
#include <string_view>
namespace himalaya::shaders_${ARG_ID} {
// Words of the shader whose source file name is `name`; empty when no such shader was built.
// Thread-safe (read-only data).
[[nodiscard]] std::span<const uint32_t> find(std::string_view name);
}  // namespace himalaya::shaders_${ARG_ID}
")
  set(registry "${CMAKE_CURRENT_BINARY_DIR}/shaders_${ARG_ID}_registry.cpp")
  file(GENERATE OUTPUT "${registry}" CONTENT
"// Generated by HimalayaShaders.cmake: embedded SPIR-V of this module's shaders.
#include <himalaya/shaders_${ARG_ID}.h>
#include <utility>
namespace himalaya::shaders_${ARG_ID} {
namespace {
${entries}
constexpr std::pair<std::string_view, std::span<const uint32_t>> kTable[] = {
${table}};
}  // namespace
std::span<const uint32_t> find(std::string_view name) {
    for (const auto& [key, words] : kTable) {
        if (key == name) return words;
    }
    return {};
}
}  // namespace himalaya::shaders_${ARG_ID}
")
  target_sources(${target} PRIVATE "${registry}" ${incs})
  target_include_directories(${target} PRIVATE "$<BUILD_INTERFACE:${gen_include}>" "$<BUILD_INTERFACE:${out_dir}>")
endfunction()
