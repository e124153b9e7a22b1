# cmake -DPREFIX=DIR -P check_tree.cmake: the installed tree has the command, the
# libraries, the package files and the headers, and no .cc file.
foreach(f bin/cpsim lib/cmake/cpsim/cpsimConfig.cmake lib/cmake/cpsim/cpsimConfigVersion.cmake
          lib/cmake/cpsim/cpsimPipelineTargets.cmake lib/cmake/cpsim/cpsimSimTargets.cmake
          include/cpsim/pipeline/decode/decoder.h include/cpsim/pipeline/core/version.h
          include/cpsim/sim/render/renderer.h)
  if(NOT EXISTS ${PREFIX}/${f})
    message(FATAL_ERROR "${PREFIX}/${f}: expected in the installed tree")
  endif()
endforeach()
file(GLOB_RECURSE sources RELATIVE ${PREFIX} ${PREFIX}/*.cc)
if(sources)
  message(FATAL_ERROR "installed tree holds source files: ${sources}")
endif()
file(GLOB libs ${PREFIX}/lib/libcpsim_*.a)
list(LENGTH libs n)
if(n LESS 9)
  message(FATAL_ERROR "expected at least 9 cpsim libraries in ${PREFIX}/lib, found ${n}: ${libs}")
endif()
message(STATUS "installed tree: ${n} libraries, headers, package files")
