# labelmesh::deal_ii: deal.II's usage requirements as one INTERFACE target, so that labelmesh_dealii
# and labelmesh_fem can pass them on to whoever links them (in this tree and from an installed
# labelmesh). deal_ii_setup_target cannot do that: it adds deal.II's include directories PRIVATE,
# links the bare target deal.ii (which carries no include directories) and sets LINK_FLAGS.
# This adds what deal_ii_setup_target adds (include directories, compiler flags and definitions,
# linker flags, the library) for the flavour LABELMESH_DEAL_II_FLAVOR (RELEASE or DEBUG) and
# needs the variables of find_package(deal.II). Used by CMakeLists.txt and by labelmeshConfig.cmake.
if(NOT TARGET labelmesh::deal_ii)
  if(NOT TARGET ${DEAL_II_TARGET_${LABELMESH_DEAL_II_FLAVOR}})
    include(${DEAL_II_TARGET_CONFIG})
    set(DEAL_II_TARGET_CONFIG_INCLUDED TRUE)
  endif()
  add_library(labelmesh::deal_ii INTERFACE IMPORTED)
  set(_labelmesh_flags
    "${DEAL_II_CXX_FLAGS} ${DEAL_II_CXX_FLAGS_${LABELMESH_DEAL_II_FLAVOR}}")
  separate_arguments(_labelmesh_flags)
  set(_labelmesh_link_flags
    "${DEAL_II_LINKER_FLAGS} ${DEAL_II_LINKER_FLAGS_${LABELMESH_DEAL_II_FLAVOR}}")
  separate_arguments(_labelmesh_link_flags)
  target_include_directories(labelmesh::deal_ii SYSTEM INTERFACE ${DEAL_II_INCLUDE_DIRS})
  target_compile_options(labelmesh::deal_ii INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:${_labelmesh_flags}>)
  target_compile_definitions(labelmesh::deal_ii INTERFACE
    ${DEAL_II_USER_DEFINITIONS} ${DEAL_II_USER_DEFINITIONS_${LABELMESH_DEAL_II_FLAVOR}})
  target_link_options(labelmesh::deal_ii INTERFACE ${_labelmesh_link_flags})
  target_link_libraries(labelmesh::deal_ii INTERFACE ${DEAL_II_TARGET_${LABELMESH_DEAL_II_FLAVOR}})
  unset(_labelmesh_flags)
  unset(_labelmesh_link_flags)
endif()
