# Google Benchmark programs, one per hot path. Each reports absolute times and,
# where a target is a ratio, a baseline measured in the same process.
# tools/bench runs them all and prints one table (docs/performance.md).
function(cpsim_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cc)
    add_executable(${name} ${name}.cc)
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark cpsim_warnings cpsim_opt)
    target_compile_definitions(${name} PRIVATE CPSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                               CPSIM_TEST_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data")
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  endif()
endfunction()

cpsim_add_benchmark(bench_render DEPS cpsim_render cpsim_scene embree)
cpsim_add_benchmark(bench_decode DEPS cpsim_decode cpsim_heads)
cpsim_add_benchmark(bench_pose DEPS cpsim_pose opencv_calib3d opencv_core)
cpsim_add_benchmark(bench_eval DEPS cpsim_eval)
cpsim_add_benchmark(bench_dataset DEPS cpsim_dataset cpsim_render cpsim_scene)
