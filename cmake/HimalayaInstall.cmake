# install + find_package(himalaya CONFIG [COMPONENTS ...]) for hosts that embed the library.
# One export set per module (himalaya-<module>-targets.cmake), so that a host asking for the
# `post` component loads, and needs the packages of, `post`, `graph`, `rhi` and `base` only.
# Nothing internal is exported: warnings are build-only, shaders are compiled into their module,
# VMA's header is installed under include/himalaya/third_party.
include(CMakePackageConfigHelpers)
set(config_dir "${CMAKE_INSTALL_LIBDIR}/cmake/himalaya")
get_property(modules GLOBAL PROPERTY HIMALAYA_MODULES)
foreach(module IN LISTS modules)
  install(TARGETS himalaya_${module} EXPORT himalaya-${module}-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(EXPORT himalaya-${module}-targets NAMESPACE himalaya:: DESTINATION "${config_dir}")
  get_property(dir GLOBAL PROPERTY HIMALAYA_MODULE_DIR_${module})
  install(DIRECTORY "${dir}/include/" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endforeach()
install(FILES "${HIMALAYA_VMA_INCLUDE}/vk_mem_alloc.h" DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/himalaya/third_party)
set(HIMALAYA_CONFIG_MODULES "${modules}")
set(HIMALAYA_CONFIG_SHARED "${BUILD_SHARED_LIBS}")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/himalayaConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/himalayaConfig.cmake" INSTALL_DESTINATION "${config_dir}")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/himalayaConfigVersion.cmake" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/himalayaConfig.cmake" "${PROJECT_BINARY_DIR}/himalayaConfigVersion.cmake"
  DESTINATION "${config_dir}")
if(TARGET himalaya)
  install(TARGETS himalaya RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(EXISTS "${PROJECT_SOURCE_DIR}/weights")
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/weights/" DESTINATION "${CMAKE_INSTALL_DATADIR}/himalaya/weights"
    FILES_MATCHING PATTERN "*.tza" PATTERN "*.md")
endif()
