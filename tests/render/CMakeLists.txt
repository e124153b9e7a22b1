# Tests of sim/render (docs/rendering.md). The preview tool writes PNGs to look at.
add_executable(render_preview ${CMAKE_SOURCE_DIR}/tools/render_preview.cc)  # a viewing tool, not a test
target_link_libraries(render_preview PRIVATE cpsim_render opencv_imgcodecs opencv_core cpsim_warnings cpsim_opt)
set_target_properties(render_preview PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

cpsim_add_test(test_render
  SOURCES
    test_depth.cc
    test_determinism.cc
    test_ids.cc
    test_visibility.cc
    test_shading.cc
    test_aa.cc
    test_tessellate.cc
    test_sampling.cc
    test_inputs.cc
  DEPS cpsim_render
  LABELS render)
