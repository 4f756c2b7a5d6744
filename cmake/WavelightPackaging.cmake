# Installs the library, its header, a CMake package (find_package(wavelight CONFIG) gives
# wavelight::wavelight) and a pkg-config file.
include(CMakePackageConfigHelpers)
install(TARGETS wavelight EXPORT wavelightTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  PUBLIC_HEADER DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS relight RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The plotting script of relight report, which looks for it in ../share/wavelight beside itself.
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/wavelight)
set(WL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wavelight)
install(EXPORT wavelightTargets NAMESPACE wavelight:: DESTINATION ${WL_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/wavelightConfig.cmake.in
  ${PROJECT_BINARY_DIR}/wavelightConfig.cmake INSTALL_DESTINATION ${WL_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/wavelightConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/wavelightConfig.cmake ${PROJECT_BINARY_DIR}/wavelightConfigVersion.cmake
  DESTINATION ${WL_CMAKE_DIR})
# The .pc file finds its prefix from its own location, so an installed tree can be moved.
file(RELATIVE_PATH WL_PC_TO_PREFIX /root/${CMAKE_INSTALL_LIBDIR}/pkgconfig /root)
string(REGEX REPLACE "/$" "" WL_PC_TO_PREFIX "${WL_PC_TO_PREFIX}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/wavelight.pc.in ${PROJECT_BINARY_DIR}/wavelight.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/wavelight.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
