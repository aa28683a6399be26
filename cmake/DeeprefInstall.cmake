# `cmake --install`: the deepref command, the libraries (installed with their
# public headers by deepref_module_library, cmake/DeeprefTargets.cmake), and the
# package files that let another project use them:
#   find_package(deepref CONFIG)  -> deepref::deep, deepref::deep_exr, deepref::renderer, ...
#   pkg-config deepref            -> the compositing libraries (common, deep, deep_exr)
# The Python module installs itself (python/CMakeLists.txt).
include(CMakePackageConfigHelpers)

install(TARGETS deepref RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Header-only dependencies of the renderer's public headers (GLM) and of
# deepref_tessellate (OpenSubdiv) and deepref_volume (OpenVDB), found by path in
# cmake/Dependencies.cmake.
set_target_properties(deepref_glm PROPERTIES EXPORT_NAME glm)
set_target_properties(deepref_opensubdiv PROPERTIES EXPORT_NAME opensubdiv)
set_target_properties(deepref_openvdb PROPERTIES EXPORT_NAME openvdb)
install(TARGETS deepref_glm deepref_opensubdiv deepref_openvdb EXPORT deeprefTargets)

install(EXPORT deeprefTargets NAMESPACE deepref:: DESTINATION ${DEEPREF_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/deeprefConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/deeprefConfig.cmake
  INSTALL_DESTINATION ${DEEPREF_INSTALL_CMAKEDIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/deeprefConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/deeprefConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/deeprefConfigVersion.cmake
  DESTINATION ${DEEPREF_INSTALL_CMAKEDIR})

file(RELATIVE_PATH DEEPREF_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(${PROJECT_SOURCE_DIR}/cmake/deepref.pc.in ${CMAKE_CURRENT_BINARY_DIR}/deepref.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/deepref.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
