# Side-by-side benchmark against CGAL Mesh_3. A standalone project, deliberately not part of the
# labelmesh build or its ctest run (labelmesh itself does not depend on CGAL):
#
#   cmake -S tests/benchmarks -B build-cgal-bench -G Ninja -DCMAKE_BUILD_TYPE=Release
#   ninja -C build-cgal-bench cgal_mesh3
#
# run_benchmarks.sh does this and runs the comparison.
cmake_minimum_required(VERSION 3.18)
# ITK's config probes HDF5 with the C compiler, hence C.
project(labelmesh_benchmarks C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(CGAL REQUIRED)
find_package(ITK REQUIRED COMPONENTS ITKCommon ITKIOImageBase ITKIONIFTI ITKIONRRD ITKIOMeta
  ITKIOTIFF ITKIOVTK ITKIOMRC)
include(${ITK_USE_FILE}) # registers the image IO factories of the components above

add_executable(cgal_mesh3 cgal_mesh3.cc)
target_link_libraries(cgal_mesh3 CGAL::CGAL ${ITK_LIBRARIES})
