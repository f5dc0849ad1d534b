# fem: Poisson and linear elasticity on labelmesh meshes with deal.II + PETSc (serial or MPI
# through parallel::fullydistributed::Triangulation), parameters from parameters/*.prm files.
# Six translation units (each deal.II-heavy TU costs ~20 s and 1.5 GB to compile).
add_library(labelmesh_fem STATIC
  parameters.cc mesh.cc linear_problem.cc poisson.cc elasticity.cc nested_spheres.cc)
target_include_directories(labelmesh_fem PUBLIC ${PROJECT_SOURCE_DIR})
# deal_ii_setup_target uses plain target_link_libraries: no PUBLIC/PRIVATE keywords here.
target_link_libraries(labelmesh_fem labelmesh_dealii labelmesh_io labelmesh_core)
deal_ii_setup_target(labelmesh_fem)
