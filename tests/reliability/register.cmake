# Registers the reliability tests in a build whose tests/CMakeLists.txt does not
# list "reliability" yet (once it does, this file is not needed; both together
# are harmless). Use:
#   cmake -S . -B build-x -DCMAKE_PROJECT_INCLUDE=$PWD/tests/reliability/register.cmake ...
# CMake includes it at the end of project(); the deferred call runs after the
# top-level CMakeLists.txt, when cpsim_add_test and the cpsim target exist.
function(cpsim_register_reliability_tests)
  if(CPSIM_BUILD_TESTS)
    include(${CMAKE_SOURCE_DIR}/tests/reliability/tests.cmake)
  endif()
endfunction()
cmake_language(DEFER CALL cpsim_register_reliability_tests)
