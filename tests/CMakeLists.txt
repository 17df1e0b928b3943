find_package(GTest REQUIRED)
include(GoogleTest)

# Environment of every test (set by the test support code itself, see support/test_env.cpp:
# gtest_discover_tests cannot carry a list-valued ENVIRONMENT property): GPU tests run on lavapipe,
# selected explicitly so a machine with a GPU also runs them there, with the validation layer.
set(HIMALAYA_LVP_ICD "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json" CACHE FILEPATH "lavapipe ICD manifest")

file(GLOB HIMALAYA_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp")
add_library(himalaya_test_support STATIC ${HIMALAYA_TEST_SUPPORT_SOURCES})
target_include_directories(himalaya_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(himalaya_test_support PUBLIC himalaya::rhi GTest::gtest PRIVATE himalaya::warnings)
target_compile_definitions(himalaya_test_support PUBLIC
  HIMALAYA_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/output"
  HIMALAYA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HIMALAYA_LVP_ICD="${HIMALAYA_LVP_ICD}"
  HIMALAYA_TSAN_SUPPRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/tsan.supp"
  HIMALAYA_LSAN_SUPPRESSIONS="${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
if(TARGET himalaya)
  target_compile_definitions(himalaya_test_support PUBLIC HIMALAYA_BINARY="$<TARGET_FILE:himalaya>")
endif()

# One test executable per folder (rhi, framework, passes, app); every *_test.cpp in it is part of
# it. Each GoogleTest case becomes its own CTest test, so `ctest -j` spreads them.
function(himalaya_test_suite dir)
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cpp")
  if(NOT srcs)
    return()
  endif()
  set(name himalaya_${dir}_tests)
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE himalaya_test_support GTest::gtest_main himalaya::warnings
                                        spdlog::spdlog ${ARGN})
  if(TARGET himalaya_asan_keep_loaded)
    target_link_libraries(${name} PRIVATE himalaya_asan_keep_loaded)
  endif()
  if(TARGET himalaya AND dir STREQUAL "app")
    add_dependencies(${name} himalaya)  # end-to-end tests run the real binary
  endif()
  gtest_discover_tests(${name}
    TEST_PREFIX "${dir}."
    DISCOVERY_TIMEOUT 120
    PROPERTIES LABELS "${dir}")
endfunction()

himalaya_test_suite(base himalaya::base)
himalaya_test_suite(rhi)
himalaya_test_suite(graph himalaya::graph himalaya::io)
himalaya_test_suite(io himalaya::io OpenEXR::OpenEXR PNG::PNG)
himalaya_test_suite(scene himalaya::scene)
himalaya_test_suite(denoise himalaya::denoise himalaya::denoise_backends himalaya::denoise_atrous
                    himalaya::denoise_unet himalaya::denoise_oidn himalaya::io OpenEXR::OpenEXR DNNL::dnnl)
himalaya_test_suite(denoise_gpu himalaya::denoise_gpu himalaya::denoise_unet himalaya::denoise_backends himalaya::graph)
himalaya_test_suite(passes himalaya::post himalaya::sources himalaya::io $<TARGET_NAME_IF_EXISTS:himalaya::ocio>)
if(TARGET himalaya::ocio)
  target_compile_definitions(himalaya_passes_tests PRIVATE HIMALAYA_HAS_OCIO=1)
endif()
himalaya_test_suite(renderer himalaya::renderer himalaya::io)
if(TARGET himalaya)
  himalaya_test_suite(app himalaya::renderer himalaya::io himalaya::denoise_unet OpenEXR::OpenEXR
                      nlohmann_json::nlohmann_json $<TARGET_NAME_IF_EXISTS:himalaya::ocio>)
  if(TARGET himalaya::ocio)
    target_compile_definitions(himalaya_app_tests PRIVATE HIMALAYA_HAS_OCIO=1)
  endif()
endif()

foreach(extra IN ITEMS oidn_stub)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${extra}/CMakeLists.txt")
    add_subdirectory(${extra})
  endif()
endforeach()

# The training toolkit (training/, Python + PyTorch on the CPU, Debian's python3-torch): one CTest
# test per unittest case group so `ctest -j` spreads them. Skipped where that interpreter is absent.
set(HIMALAYA_TRAINING_PYTHON "/usr/bin/python3" CACHE FILEPATH "Python with torch and numpy for the training tests")
if(EXISTS "${HIMALAYA_TRAINING_PYTHON}" AND EXISTS "${PROJECT_SOURCE_DIR}/training/tests")
  foreach(case IN ITEMS test_data test_export test_tools test_train.TrainTest.test_loss_decreases_and_resume_is_exact
                        test_train.TrainTest.test_time_limit test_train.TrainTest.test_bf16_autocast_and_exposure_modes
                        test_train.TrainTest.test_warm_start_from_more_inputs)
    string(REGEX REPLACE "^test_([a-z]+).*\\.test_(.*)$" "\\1.\\2" name "${case}")
    string(REGEX REPLACE "^test_" "" name "${name}")
    add_test(NAME training.${name} COMMAND "${HIMALAYA_TRAINING_PYTHON}" -m unittest -v ${case}
             WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}/training/tests")
    set_tests_properties(training.${name} PROPERTIES LABELS training TIMEOUT 300
                         ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;OMP_NUM_THREADS=2")
  endforeach()
endif()

# Soak (issue 14): frames with auto-denoise and camera changes, memory and validation checked. The
# short run is part of the suite; docs/reliability.md gives the long command (>= 20,000 frames).
add_executable(himalaya_soak soak/soak.cpp)
target_link_libraries(himalaya_soak PRIVATE himalaya_test_support himalaya::renderer himalaya::warnings)
if(TARGET himalaya_asan_keep_loaded)
  target_link_libraries(himalaya_soak PRIVATE himalaya_asan_keep_loaded)  # LSan names lavapipe's frames
endif()
# Under ASan freed memory sits in its quarantine (256 MiB by default) before reuse, so host RSS grows
# by design there: the flat-memory check is the ci build's; the ASan run checks leaks and errors.
set(_soak_rss_limit "")
if(HIMALAYA_ENABLE_ASAN)
  set(_soak_rss_limit --max-rss-growth-mib 512)
endif()
add_test(NAME soak.Short COMMAND himalaya_soak --frames 1200 --width 32 --height 32 --camera-every 500 ${_soak_rss_limit})
set_tests_properties(soak.Short PROPERTIES LABELS soak TIMEOUT 600)
