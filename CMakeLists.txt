cmake_minimum_required(VERSION 3.18)
# ITK's config probes HDF5 with the C compiler, hence C.
project(labelmesh VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
# Compressed VTK XML data (mesher/input/vtk_data_array.cc); the io tests compress with it too.
find_package(ZLIB REQUIRED)
# The ITK modules labelmesh_io links (labelmeshConfig.cmake finds the same ones).
set(LABELMESH_ITK_COMPONENTS ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta ITKIOTIFF
  ITKIOVTK ITKIOMRC ITKIOGIPL ITKIOMINC ITKImageIntensity)
find_package(ITK REQUIRED COMPONENTS ${LABELMESH_ITK_COMPONENTS})
find_package(deal.II 9.4 REQUIRED HINTS ${DEAL_II_DIR} /usr/share/cmake/deal.II)
# deal.II's usage requirements as the target labelmesh::deal_ii, in the flavour
# deal_ii_setup_target picks for this build type.
if(CMAKE_BUILD_TYPE STREQUAL "Debug" AND DEAL_II_BUILD_TYPE MATCHES "Debug")
  set(LABELMESH_DEAL_II_FLAVOR DEBUG)
else()
  set(LABELMESH_DEAL_II_FLAVOR RELEASE)
endif()
include(cmake/labelmeshDealII.cmake)
find_package(GTest REQUIRED)

enable_testing()
# Install directories (CMAKE_INSTALL_INCLUDEDIR and so on), used by the targets' include paths.
include(GNUInstallDirs)

add_subdirectory(mesher)
add_subdirectory(fem)
add_subdirectory(examples)
add_subdirectory(tests)

# cmake --install: headers, libraries, the CLI, parameters/*.prm and the CMake package
# (find_package(labelmesh), targets labelmesh::core, ::io, ::dealii, ::fem).
include(cmake/install.cmake)
