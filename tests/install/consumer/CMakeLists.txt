# A program outside the labelmesh tree that uses an installed labelmesh through find_package, as a
# user's project would (tests/install/find_package.sh builds it against a fresh install).
cmake_minimum_required(VERSION 3.18)
project(labelmesh_consumer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

find_package(labelmesh 0.1 REQUIRED)

add_executable(consumer consumer.cc)
# labelmesh::dealii brings deal.II (headers, flags, library) and labelmesh::core; labelmesh::io
# brings ITK only at the link (it is a static library that uses ITK privately).
target_link_libraries(consumer PRIVATE labelmesh::dealii labelmesh::io)
