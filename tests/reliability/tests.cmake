# The reliability test targets (included by tests/reliability/CMakeLists.txt).
# Each test runs CPSIM_BINARY_DIR/cpsim as a child process, so
# each depends on the cpsim target.
set(CPSIM_RELIABILITY_DIR ${CMAKE_SOURCE_DIR}/tests/reliability)
foreach(name bad_input data_safety numerics determinism interruption limits cluster external_predictions)
  if(EXISTS ${CPSIM_RELIABILITY_DIR}/test_${name}.cc AND NOT TARGET test_reliability_${name})
    cpsim_add_test(test_reliability_${name}
      SOURCES ${CPSIM_RELIABILITY_DIR}/test_${name}.cc
      DEPS cpsim_core
      LABELS reliability)
    add_dependencies(test_reliability_${name} cpsim)
  endif()
endforeach()
