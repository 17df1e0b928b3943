# One interface target carries every warning and sanitizer flag of the project.
add_library(himalaya_warnings INTERFACE)
add_library(himalaya::warnings ALIAS himalaya_warnings)
# Vulkan structs are initialised as {sType, pNext}: missing-field-initializers would flag each one.
target_compile_options(himalaya_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic
                               -Wno-missing-field-initializers>
  $<$<BOOL:${HIMALAYA_WERROR}>:-Werror>)

if(HIMALAYA_ENABLE_ASAN)
  target_compile_options(himalaya_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                     -fno-sanitize-recover=undefined)
  target_link_options(himalaya_warnings INTERFACE -fsanitize=address,undefined)
  # Keeps the Vulkan driver and layer mapped so LeakSanitizer can name (and suppress) what they
  # keep until exit; linked into the executables only (see the file).
  add_library(himalaya_asan_keep_loaded OBJECT "${CMAKE_CURRENT_LIST_DIR}/asan_keep_loaded.c")
  target_compile_options(himalaya_asan_keep_loaded PRIVATE -fsanitize=address,undefined)
  target_link_libraries(himalaya_asan_keep_loaded INTERFACE ${CMAKE_DL_LIBS})
endif()
if(HIMALAYA_ENABLE_FUZZ)
  # Coverage instrumentation for libFuzzer in every module; the fuzz targets add -fsanitize=fuzzer.
  target_compile_options(himalaya_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                                                     -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(himalaya_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(HIMALAYA_ENABLE_TSAN)
  target_compile_options(himalaya_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(himalaya_warnings INTERFACE -fsanitize=thread)
endif()
