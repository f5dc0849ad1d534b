# fem: Poisson and linear elasticity on labelmesh meshes with deal.II + PETSc (serial or MPI
# through parallel::fullydistributed::Triangulation), parameters from parameters/*.prm files.
# Nine translation units (each deal.II-heavy TU costs ~20 s and 1.5 GB to compile).
add_library(labelmesh_fem STATIC
  parameters.cc mesh.cc linear_problem.cc poisson.cc elasticity.cc nested_spheres.cc kellogg.cc
  remeshing_loop.cc dealii_refinement.cc)
add_library(labelmesh::fem ALIAS labelmesh_fem)
set_target_properties(labelmesh_fem PROPERTIES EXPORT_NAME fem)
target_include_directories(labelmesh_fem PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/labelmesh>)
# deal.II PUBLIC through labelmesh::deal_ii (cmake/labelmeshDealII.cmake), as labelmesh_dealii.
target_link_libraries(labelmesh_fem PUBLIC labelmesh::deal_ii labelmesh::dealii labelmesh::io
  labelmesh::core)
