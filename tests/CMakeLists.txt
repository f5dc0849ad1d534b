# Unit and integration tests (GoogleTest, run by ctest). Benchmarks live in benchmarks/ and are
# not part of the test run.
include(GoogleTest)

set(LABELMESH_DATA_DIR ${PROJECT_SOURCE_DIR}/examples/data)

# Core tests: no deal.II, no ITK; quick to build.
file(GLOB CORE_TEST_SOURCES CONFIGURE_DEPENDS unit/*.cc)
add_executable(core_tests ${CORE_TEST_SOURCES})
target_link_libraries(core_tests labelmesh::core GTest::gtest_main)
target_compile_definitions(core_tests PRIVATE LABELMESH_DATA_DIR="${LABELMESH_DATA_DIR}")
gtest_discover_tests(core_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900)

# Image reading tests (ITK).
file(GLOB IO_TEST_SOURCES CONFIGURE_DEPENDS io/*.cc)
if(IO_TEST_SOURCES)
  add_executable(io_tests ${IO_TEST_SOURCES})
  target_include_directories(io_tests PRIVATE ${ITK_INCLUDE_DIRS})
  target_link_libraries(io_tests labelmesh::io labelmesh::core ${ITK_LIBRARIES} ZLIB::ZLIB
    GTest::gtest_main)
  target_compile_definitions(io_tests PRIVATE LABELMESH_DATA_DIR="${LABELMESH_DATA_DIR}")
  gtest_discover_tests(io_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900)
endif()

# Tests that go through deal.II (adapter, read-back, a Poisson solve).
file(GLOB DEALII_TEST_SOURCES CONFIGURE_DEPENDS dealii/*.cc)
if(DEALII_TEST_SOURCES)
  add_executable(dealii_tests ${DEALII_TEST_SOURCES})
  target_link_libraries(dealii_tests labelmesh::dealii labelmesh::io labelmesh::core GTest::gtest)
  target_compile_definitions(dealii_tests PRIVATE LABELMESH_DATA_DIR="${LABELMESH_DATA_DIR}")
  deal_ii_setup_target(dealii_tests)
  gtest_discover_tests(dealii_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 900)
endif()

# The command-line tool end to end: real data, bad input, every output format.
file(GLOB CLI_TESTS CONFIGURE_DEPENDS cli/*.sh)
foreach(script ${CLI_TESTS})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${script} $<TARGET_FILE:labelmesh> ${LABELMESH_DATA_DIR})
  set_tests_properties(cli.${name} PROPERTIES TIMEOUT 900)
endforeach()

# The installed package (issue 15): cmake --install into build/tests/install/work/prefix, then an
# out-of-tree project (tests/install/consumer) built against it with find_package(labelmesh).
if(TARGET labelmesh AND TARGET labelmesh::fem)
  add_test(NAME install.find_package
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/find_package.sh ${CMAKE_COMMAND}
      ${CMAKE_GENERATOR} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}
      ${CMAKE_CURRENT_BINARY_DIR}/install/work ${LABELMESH_DATA_DIR}/brodmann/brodmann.nii.gz)
  set_tests_properties(install.find_package PROPERTIES TIMEOUT 900)
endif()

# Corrupt and hostile inputs, output collisions (tests/fuzz/README.md).
add_subdirectory(fuzz)

# Hex and quad meshes on p4est (parallel::distributed::Triangulation) across 2 MPI ranks: the
# HexP4est tests of dealii_tests are collective.
if(TARGET dealii_tests)
  find_program(LABELMESH_MPIEXEC NAMES mpirun mpiexec)
  if(LABELMESH_MPIEXEC)
    add_test(NAME dealii_tests.HexP4est.two_ranks
      COMMAND ${LABELMESH_MPIEXEC} -np 2 --allow-run-as-root --oversubscribe
        $<TARGET_FILE:dealii_tests> --gtest_filter=HexP4est.*)
    set_tests_properties(dealii_tests.HexP4est.two_ranks PROPERTIES TIMEOUT 900)
  endif()
endif()

# fem/ (issue 5): Poisson and elasticity tests, serial and on 2 MPI ranks; the tutorial programs.
add_subdirectory(fem)

# The tutorial without fem/ (examples/heterogeneous_poisson.cc) exits with 1 if one of its checks
# fails: on the Brodmann atlas at 8 mm elements, and on the nested spheres at 32^3 voxels.
if(TARGET heterogeneous_poisson)
  set(RUN_EXAMPLE bash ${CMAKE_CURRENT_SOURCE_DIR}/fem/run_example.sh)
  add_test(NAME examples.heterogeneous_poisson
    COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/heterogeneous_poisson
      heterogeneous_poisson.vtu $<TARGET_FILE:heterogeneous_poisson> --size 8)
  add_test(NAME examples.heterogeneous_poisson.phantom
    COMMAND ${RUN_EXAMPLE} ${CMAKE_CURRENT_BINARY_DIR}/examples/heterogeneous_poisson-phantom
      heterogeneous_poisson.vtu $<TARGET_FILE:heterogeneous_poisson> --phantom 32)
  set_tests_properties(examples.heterogeneous_poisson examples.heterogeneous_poisson.phantom
    PROPERTIES TIMEOUT 300)
endif()

# Benchmark programs that need the build (not tests; run by tests/benchmarks/*.sh).
add_executable(benchmark_mesh_per_rank benchmarks/mesh_per_rank.cc)
target_link_libraries(benchmark_mesh_per_rank labelmesh::dealii labelmesh::io labelmesh::core)
deal_ii_setup_target(benchmark_mesh_per_rank)
