# cmake --install BUILD --prefix P puts into P:
#   include/labelmesh/{mesher,fem}/...h  the public headers, so "mesher/..." includes work
#   lib/liblabelmesh_*.a                  the static libraries
#   bin/labelmesh                         the command-line tool
#   share/labelmesh/parameters/*.prm      the parameter files
#   lib/cmake/labelmesh/                  labelmeshConfig.cmake, its version file, the targets
# The bundled maps in examples/data are not installed.
include(CMakePackageConfigHelpers)

set(LABELMESH_CMAKE_INSTALL_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/labelmesh)
set(LABELMESH_PARAMETERS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/labelmesh/parameters)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/mesher ${PROJECT_SOURCE_DIR}/fem
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/labelmesh
  FILES_MATCHING PATTERN "*.h"
  PATTERN "cli" EXCLUDE)

set(LABELMESH_LIBRARIES labelmesh_core labelmesh_io)
foreach(library labelmesh_dealii labelmesh_fem)
  if(TARGET ${library})
    list(APPEND LABELMESH_LIBRARIES ${library})
  endif()
endforeach()
install(TARGETS ${LABELMESH_LIBRARIES} EXPORT labelmeshTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
if(TARGET labelmesh)
  install(TARGETS labelmesh RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(DIRECTORY ${PROJECT_SOURCE_DIR}/parameters/ DESTINATION ${LABELMESH_PARAMETERS_INSTALL_DIR}
  FILES_MATCHING PATTERN "*.prm")

install(EXPORT labelmeshTargets NAMESPACE labelmesh:: DESTINATION ${LABELMESH_CMAKE_INSTALL_DIR})
string(REPLACE ";" " " LABELMESH_ITK_COMPONENTS "${LABELMESH_ITK_COMPONENTS}")
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/labelmeshConfig.cmake.in
  ${PROJECT_BINARY_DIR}/labelmeshConfig.cmake
  INSTALL_DESTINATION ${LABELMESH_CMAKE_INSTALL_DIR}
  PATH_VARS CMAKE_INSTALL_INCLUDEDIR LABELMESH_PARAMETERS_INSTALL_DIR)
# 0.x: a new minor version may change the interface.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/labelmeshConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/labelmeshConfig.cmake
  ${PROJECT_BINARY_DIR}/labelmeshConfigVersion.cmake
  ${CMAKE_CURRENT_LIST_DIR}/labelmeshDealII.cmake
  DESTINATION ${LABELMESH_CMAKE_INSTALL_DIR})
