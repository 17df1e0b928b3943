# A stand-in for libOpenImageDenoise.so.2 that the oidn backend tests load through
# HIMALAYA_OIDN_LIBRARY: it implements the C entry points the backend uses, records every call,
# checks image layouts and fails on request (see oidn_stub.c).
add_library(himalaya_oidn_stub SHARED oidn_stub.c)
set_target_properties(himalaya_oidn_stub PROPERTIES
  OUTPUT_NAME OpenImageDenoise_stub
  SOVERSION 2
  C_STANDARD 11
  C_STANDARD_REQUIRED ON
  C_VISIBILITY_PRESET default)
target_compile_options(himalaya_oidn_stub PRIVATE -Wall -Wextra -Wpedantic)
target_link_libraries(himalaya_oidn_stub PRIVATE himalaya::warnings)

if(TARGET himalaya_denoise_tests)
  add_dependencies(himalaya_denoise_tests himalaya_oidn_stub)
  target_compile_definitions(himalaya_denoise_tests PRIVATE
    HIMALAYA_OIDN_STUB="$<TARGET_FILE:himalaya_oidn_stub>")
  target_link_libraries(himalaya_denoise_tests PRIVATE ${CMAKE_DL_LIBS})
endif()
