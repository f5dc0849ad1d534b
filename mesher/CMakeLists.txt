# The mesher: a core library without deal.II (fast to build and test), the ITK image reader, the
# deal.II adapter, and the command-line tool, which does not load deal.II (its 230 libraries cost
# every run 0.3 s and 140 MiB). The folders are the pipeline's stages.

file(GLOB LABELMESH_CORE_SOURCES CONFIGURE_DEPENDS
  core/*.cc volume/*.cc octree/*.cc hermite/*.cc minimizers/*.cc elements/*.cc quality/*.cc output/*.cc
  report/*.cc improvement/tet/*.cc improvement/hex/*.cc pipeline/*.cc input/*.cc parameters/*.cc)
list(FILTER LABELMESH_CORE_SOURCES EXCLUDE REGEX ".*/volume/read_.*\\.cc$")

# Targets are named labelmesh_*; the aliases labelmesh::core, ::io, ::dealii are the names an
# installed labelmesh exports (cmake/install.cmake, EXPORT_NAME).
add_library(labelmesh_core STATIC ${LABELMESH_CORE_SOURCES})
add_library(labelmesh::core ALIAS labelmesh_core)
set_target_properties(labelmesh_core PROPERTIES EXPORT_NAME core)
# Includes are "mesher/..." from the repository root, "mesher/..." from include/labelmesh installed.
target_include_directories(labelmesh_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/labelmesh>)
target_link_libraries(labelmesh_core PUBLIC Eigen3::Eigen Threads::Threads)
# Ceres: the Jacobian optimization of hex meshes (improvement/hex/jacobian_*.cc), private to the
# core.
find_package(Ceres REQUIRED)
target_link_libraries(labelmesh_core PRIVATE Ceres::ceres)
# zlib: compressed VTK XML data (input/vtk_data_array.cc: deal.II's .vtu files), private.
target_link_libraries(labelmesh_core PRIVATE ZLIB::ZLIB)
# muparser: size functions h(x,y,z) (parameters/size_function.cc), private.
find_path(LABELMESH_MUPARSER_INCLUDE_DIR muParser.h REQUIRED)
find_library(LABELMESH_MUPARSER_LIBRARY muparser REQUIRED)
target_include_directories(labelmesh_core PRIVATE ${LABELMESH_MUPARSER_INCLUDE_DIR})
target_link_libraries(labelmesh_core PRIVATE ${LABELMESH_MUPARSER_LIBRARY})
target_compile_options(labelmesh_core PRIVATE -Wall -Wextra)

# Image input through ITK (NIfTI, NRRD, MetaImage, MRC, TIFF, VTK).
file(GLOB LABELMESH_IO_SOURCES CONFIGURE_DEPENDS volume/read_*.cc)
add_library(labelmesh_io STATIC ${LABELMESH_IO_SOURCES})
add_library(labelmesh::io ALIAS labelmesh_io)
set_target_properties(labelmesh_io PROPERTIES EXPORT_NAME io)
target_include_directories(labelmesh_io PRIVATE ${ITK_INCLUDE_DIRS})
target_link_libraries(labelmesh_io PUBLIC labelmesh_core PRIVATE ${ITK_LIBRARIES})

# deal.II adapter: the only mesher code that includes deal.II headers.
file(GLOB LABELMESH_DEALII_SOURCES CONFIGURE_DEPENDS dealii/*.cc)
if(LABELMESH_DEALII_SOURCES)
  add_library(labelmesh_dealii STATIC ${LABELMESH_DEALII_SOURCES})
  add_library(labelmesh::dealii ALIAS labelmesh_dealii)
  set_target_properties(labelmesh_dealii PROPERTIES EXPORT_NAME dealii)
  # deal.II PUBLIC through labelmesh::deal_ii (cmake/labelmeshDealII.cmake), not
  # deal_ii_setup_target: its include directories would stay private to this target.
  target_link_libraries(labelmesh_dealii PUBLIC labelmesh::deal_ii labelmesh_core)
endif()

file(GLOB LABELMESH_CLI_SOURCES CONFIGURE_DEPENDS cli/*.cc)
if(LABELMESH_CLI_SOURCES)
  add_executable(labelmesh ${LABELMESH_CLI_SOURCES})
  target_link_libraries(labelmesh labelmesh_io labelmesh_core)
  target_compile_options(labelmesh PRIVATE -Wall -Wextra)
  set_target_properties(labelmesh PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
endif()
