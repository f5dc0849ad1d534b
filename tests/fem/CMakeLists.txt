# fem tests: parameters, exactness of Poisson and elasticity on two-material bars, the
# nested-spheres convergence study (serial, gtest), and serial-vs-2-rank agreement (mpirun -np 2).
set(FEM_TEST_DEFINITIONS LABELMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(fem_tests main.cc poisson_test.cc elasticity_test.cc convergence_test.cc
  remeshing_loop_test.cc)
target_link_libraries(fem_tests labelmesh::fem labelmesh::dealii labelmesh::io labelmesh::core
  GTest::gtest)
target_compile_definitions(fem_tests PRIVATE ${FEM_TEST_DEFINITIONS})
deal_ii_setup_target(fem_tests)
gtest_discover_tests(fem_tests TEST_PREFIX fem. DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900)

add_executable(fem_mpi_tests main.cc mpi_test.cc)
target_link_libraries(fem_mpi_tests labelmesh::fem labelmesh::dealii labelmesh::io labelmesh::core
  GTest::gtest)
target_compile_definitions(fem_mpi_tests PRIVATE ${FEM_TEST_DEFINITIONS})
deal_ii_setup_target(fem_mpi_tests)

find_program(LABELMESH_MPIRUN NAMES mpirun mpiexec)
if(LABELMESH_MPIRUN)
  foreach(name PoissonSoftSpheresP1Amg PoissonSoftSpheresP2Mumps PoissonStaircaseQ1Amg
      ElasticityBarExactAndEqualToSerial MeshingErrorOnRankZeroReachesEveryRank
      RemeshingLoopGivesTheSerialMeshesAndErrors MeshPerRankIsTheWholeMesh
      PoissonOnAMeshPerRankIsTheSerialSolution MeshPerRankErrorsReachEveryRank
      ImprovedMeshPerRankIsTheOneRankMesh
      MeshPerRankMeshesASlabAgainWhereItsRepairReachesFurther)
    add_test(NAME fem.mpi.TwoRanks.${name}
      COMMAND ${LABELMESH_MPIRUN} -np 2 --allow-run-as-root --oversubscribe
        $<TARGET_FILE:fem_mpi_tests> --gtest_filter=TwoRanks.${name})
    set_tests_properties(fem.mpi.TwoRanks.${name} PROPERTIES TIMEOUT 900 PROCESSORS 2)
  endforeach()
endif()

# The tutorial programs run to completion at their default parameters (serially and, where MPI is
# there, on 2 ranks) and write their VTU/PVTU output.
set(RUN_EXAMPLE bash ${CMAKE_CURRENT_SOURCE_DIR}/run_example.sh)
set(SMALL_CONVERGENCE ${CMAKE_CURRENT_SOURCE_DIR}/convergence_small.prm)
foreach(example poisson elasticity)
  add_test(NAME examples.${example}
    COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/${example} ${example}.vtu
      $<TARGET_FILE:${example}>)
  set_tests_properties(examples.${example} PROPERTIES TIMEOUT 900)
endforeach()
add_test(NAME examples.convergence
  COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/convergence convergence_small.vtu
    $<TARGET_FILE:convergence> ${SMALL_CONVERGENCE})
set_tests_properties(examples.convergence PROPERTIES TIMEOUT 900)
# The remeshing loop's tutorial: its convergence table and the last cycle's solution.
add_test(NAME examples.adaptive_poisson
  COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/adaptive_poisson
    adaptive_poisson.txt $<TARGET_FILE:adaptive_poisson>)
set_tests_properties(examples.adaptive_poisson PROPERTIES TIMEOUT 900)
add_test(NAME examples.adaptive_electrode
  COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/adaptive_electrode
    adaptive_electrode.txt $<TARGET_FILE:adaptive_electrode>)
set_tests_properties(examples.adaptive_electrode PROPERTIES TIMEOUT 900)
add_test(NAME examples.adaptive_elasticity
  COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/adaptive_elasticity
    adaptive_elasticity.txt $<TARGET_FILE:adaptive_elasticity>)
set_tests_properties(examples.adaptive_elasticity PROPERTIES TIMEOUT 900)
if(LABELMESH_MPIRUN)
  add_test(NAME examples.adaptive_poisson.two_ranks
    COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/adaptive_poisson-mpi
      adaptive_poisson-07.pvtu ${LABELMESH_MPIRUN} -np 2 --allow-run-as-root --oversubscribe
      $<TARGET_FILE:adaptive_poisson>)
  set_tests_properties(examples.adaptive_poisson.two_ranks PROPERTIES TIMEOUT 900 PROCESSORS 2)
  foreach(example poisson elasticity)
    add_test(NAME examples.${example}.two_ranks
      COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/${example}-mpi ${example}.pvtu
        ${LABELMESH_MPIRUN} -np 2 --allow-run-as-root --oversubscribe $<TARGET_FILE:${example}>)
    set_tests_properties(examples.${example}.two_ranks PROPERTIES TIMEOUT 900 PROCESSORS 2)
  endforeach()
  add_test(NAME examples.convergence.two_ranks
    COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/convergence-mpi
      convergence_small.pvtu ${LABELMESH_MPIRUN} -np 2 --allow-run-as-root --oversubscribe
      $<TARGET_FILE:convergence> ${SMALL_CONVERGENCE})
  set_tests_properties(examples.convergence.two_ranks PROPERTIES TIMEOUT 900 PROCESSORS 2)
endif()
