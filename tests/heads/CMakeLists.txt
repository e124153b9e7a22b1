cpsim_add_test(test_heads
  SOURCES
    test_letterbox.cc
    test_oracle.cc
    test_npy.cc
    test_onnx.cc
    test_onnx_input_size.cc
    test_synthetic.cc
    test_head_source.cc
  DEPS cpsim_heads
  LABELS heads)

# The ONNX input size through the real binary (needs the cpsim target; label cli,
# so that tools/sanitize-check's heads subset, built without cpsim, leaves it out).
cpsim_add_test(test_onnx_cli
  SOURCES
    test_onnx_cli.cc
  DEPS cpsim_core
  LABELS cli)
add_dependencies(test_onnx_cli cpsim)

# TAO's decoded layout through the decoder and the pose stage (label infer: it
# links cpsim_infer, which the sanitizer heads subset does not build).
cpsim_add_test(test_tao_decoded
  SOURCES
    test_tao_decoded.cc
  DEPS cpsim_infer cpsim_heads cpsim_core
  LABELS infer)
# A decoded-layout model made from rendered frames' annotations, through `cpsim infer`
# (needs python3-onnx and python3-numpy, which tools/quickstart installs).
add_test(NAME TaoDecoded.CliRecoversRenderedPoses
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_tao_cli.py
                 --cpsim $<TARGET_FILE:cpsim> --work ${CMAKE_CURRENT_BINARY_DIR}/tao_cli)
set_tests_properties(TaoDecoded.CliRecoversRenderedPoses PROPERTIES LABELS cli TIMEOUT 120)
