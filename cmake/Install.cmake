# `cmake --install`: the library as package rayonet (target rayonet::rayonet, found with
# find_package(rayonet)), its public headers (include/rayonet/ and the generated version.hpp),
# the rayonet tool, and the bundled model in share/rayonet/models (where default_model_path
# looks). Internal headers are not installed: the public API hides them.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(RAYONET_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/rayonet")

install(TARGETS rayonet_lib EXPORT rayonetTargets
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
  INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/rayonet" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
install(FILES "${RAYONET_GENERATED_DIR}/rayonet/version.hpp" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/rayonet")
install(TARGETS rayonet RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(FILES "${PROJECT_SOURCE_DIR}/models/rayonet-demo.safetensors" DESTINATION "${CMAKE_INSTALL_DATADIR}/rayonet/models")

install(EXPORT rayonetTargets NAMESPACE rayonet:: DESTINATION "${RAYONET_INSTALL_CMAKEDIR}")
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/rayonetConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/rayonetConfig.cmake" INSTALL_DESTINATION "${RAYONET_INSTALL_CMAKEDIR}")
# 0.x: minor versions may change the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/rayonetConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/rayonetConfig.cmake" "${PROJECT_BINARY_DIR}/rayonetConfigVersion.cmake"
  DESTINATION "${RAYONET_INSTALL_CMAKEDIR}")
