# Vulkan context, VMA resources, pipelines, descriptors, commands, timelines, swapchain.
himalaya_module(rhi PUBLIC himalaya::base Vulkan::Vulkan PRIVATE spdlog::spdlog Threads::Threads)
# VMA is header-only; this library compiles its implementation (rhi/src/vma.cpp) unless the host
# compiles its own (HIMALAYA_VMA_IMPLEMENTATION=OFF; then the host must use the same VMA version).
target_include_directories(himalaya_rhi SYSTEM PUBLIC
  $<BUILD_INTERFACE:${HIMALAYA_VMA_INCLUDE}>
  $<INSTALL_INTERFACE:$<INSTALL_PREFIX>/${CMAKE_INSTALL_INCLUDEDIR}/himalaya/third_party>)
target_compile_definitions(himalaya_rhi PUBLIC VMA_STATIC_VULKAN_FUNCTIONS=1 VMA_DYNAMIC_VULKAN_FUNCTIONS=0)
if(NOT HIMALAYA_VMA_IMPLEMENTATION)
  set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/src/vma.cpp" PROPERTIES HEADER_FILE_ONLY ON)
endif()
