# libFuzzer targets (HIMALAYA_ENABLE_FUZZ, clang only; the `fuzz` preset): one per reader of files
# from strangers. scripts/fuzz builds and runs them over the seed corpora in corpus/<target>/.
foreach(ext IN ITEMS exr pfm png hdr)
  add_executable(himalaya_fuzz_${ext} fuzz_image.cpp)
  target_compile_definitions(himalaya_fuzz_${ext} PRIVATE HIMALAYA_FUZZ_EXT=".${ext}")
  target_link_libraries(himalaya_fuzz_${ext} PRIVATE himalaya::io himalaya::warnings)
endforeach()
add_executable(himalaya_fuzz_tza fuzz_tza.cpp)
target_link_libraries(himalaya_fuzz_tza PRIVATE himalaya::denoise_unet himalaya::warnings)
add_executable(himalaya_fuzz_gltf fuzz_gltf.cpp)
target_link_libraries(himalaya_fuzz_gltf PRIVATE himalaya::scene himalaya::warnings)
foreach(target IN ITEMS exr pfm png hdr tza gltf)
  target_link_options(himalaya_fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
