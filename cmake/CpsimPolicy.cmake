# Compiler policy, pbrt-v4 style: INTERFACE targets that every cpsim target links.
include(GNUInstallDirs)  # CMAKE_INSTALL_INCLUDEDIR for the libraries' install interface

add_library(cpsim_warnings INTERFACE)
target_compile_options(cpsim_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(CPSIM_WERROR)
  target_compile_options(cpsim_warnings INTERFACE -Werror)
endif()

add_library(cpsim_opt INTERFACE)
# No -ffast-math: results must be bit-reproducible and NaN checks must work.
target_compile_options(cpsim_opt INTERFACE $<$<CONFIG:Release>:-O2>)

if(CPSIM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(CPSIM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CPSIM_FUZZ=ON needs clang (cmake -DCMAKE_CXX_COMPILER=clang++-14)")
  endif()
  # Instrument everything for coverage; the fuzz targets add -fsanitize=fuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# cpsim_add_library(NAME SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# One static library per module (COLMAP's COLMAP_ADD_LIBRARY).
function(cpsim_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  # Headers are included by their repository path ("pipeline/core/cuboid.h"),
  # from the source tree or from the installed include/cpsim (cmake/CpsimInstall.cmake).
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cpsim>)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS}
                        PRIVATE ${ARG_PRIVATE_DEPS} cpsim_warnings cpsim_opt)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# cpsim_add_test(NAME SOURCES ... DEPS ... [LABELS ...])
# One GoogleTest executable, its tests registered individually with ctest.
# Tests run from the build directory; CPSIM_SOURCE_DIR and CPSIM_TEST_DATA_DIR
# (tests/data: the reference fixtures and probe models) are passed as compile
# definitions for fixture lookup.
function(cpsim_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main
                        cpsim_warnings cpsim_opt)
  target_compile_definitions(${name} PRIVATE
    CPSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    CPSIM_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    CPSIM_BINARY_DIR="${CMAKE_BINARY_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  gtest_discover_tests(${name}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
    DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()
