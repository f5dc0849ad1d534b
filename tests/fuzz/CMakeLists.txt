# Hostile and corrupt inputs for every image reader, the .prm reader and output collisions
# (issue 19, item 8; tests/fuzz/README.md). Two cases run at once, hence PROCESSORS 2.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME fuzz.hostile_inputs
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.py
      $<TARGET_FILE:labelmesh> ${CMAKE_CURRENT_BINARY_DIR}/work --seed 19 --jobs 2)
  set_tests_properties(fuzz.hostile_inputs PROPERTIES TIMEOUT 1200 PROCESSORS 2)
else()
  message(STATUS "python3 not found: the test fuzz.hostile_inputs is not registered")
endif()
