# Tutorial programs (deal.II step-NN style): each reads parameters/<name>.prm by default (or the
# .prm file given as its argument) and writes VTU/PVTU output into the working directory.
#   poisson      the Brodmann atlas, -div(k grad u) = f with k per Brodmann area
#   elasticity   the frog tissue map, a heterogeneous block under load, von Mises stress
#   convergence  nested spheres from soft and binary images: labelmesh vs. voxel staircase
#   adaptive_poisson  Kellogg's problem: FE error estimates refine the octree, the image is
#                meshed again (the solution-adaptive remeshing loop)
#   adaptive_electrode  the loop on the Brodmann atlas with an electrode patch on its surface
#   adaptive_elasticity  the loop on a stiff cube inclusion in a soft matrix under pressure
# and one that takes its options from the command line and does without fem/:
#   heterogeneous_poisson  labelmesh in a plain deal.II program (its own assembly and solve)
foreach(example poisson elasticity convergence adaptive_poisson adaptive_electrode
    adaptive_elasticity)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${example}.cc)
    add_executable(${example} ${example}.cc)
    target_link_libraries(${example}
      labelmesh::fem labelmesh::dealii labelmesh::io labelmesh::core)
    target_compile_definitions(${example} PRIVATE LABELMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    deal_ii_setup_target(${example})
  endif()
endforeach()

# Only the mesher and deal.II: what a deal.II user's own program links (see its header).
add_executable(heterogeneous_poisson heterogeneous_poisson.cc)
target_link_libraries(heterogeneous_poisson labelmesh::dealii labelmesh::io)
target_compile_definitions(heterogeneous_poisson PRIVATE
  LABELMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
deal_ii_setup_target(heterogeneous_poisson)
