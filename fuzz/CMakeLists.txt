# libFuzzer targets (docs/reliability.md). Configured only with -DCPSIM_FUZZ=ON
# and clang (cmake/CpsimPolicy.cmake instruments every target with
# -fsanitize=fuzzer-no-link,address,undefined); each target links -fsanitize=fuzzer.
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DCPSIM_FUZZ=ON \
#         -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCPSIM_BUILD_TESTS=OFF -DCPSIM_BUILD_BENCHMARKS=OFF
#   cmake --build build-fuzz --target cpsim_fuzz_all
#   tools/fuzz run <target> <seconds>     (seed corpora in tests/fuzz/<target>/)
function(cpsim_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} cpsim_warnings cpsim_opt)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  add_dependencies(cpsim_fuzz_all ${name})
endfunction()

add_custom_target(cpsim_fuzz_all)
cpsim_add_fuzzer(fuzz_npy SOURCES fuzz_npy.cc DEPS cpsim_heads)
cpsim_add_fuzzer(fuzz_annotation SOURCES fuzz_annotation.cc DEPS cpsim_core)
cpsim_add_fuzzer(fuzz_prediction SOURCES fuzz_prediction.cc DEPS cpsim_core)
cpsim_add_fuzzer(fuzz_scene SOURCES fuzz_scene.cc DEPS cpsim_scene)
