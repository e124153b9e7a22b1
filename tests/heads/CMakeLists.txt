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

# The ONNX input size through the real binary (needs the cpsim target).
cpsim_add_test(test_onnx_cli
  SOURCES
    test_onnx_cli.cc
  DEPS cpsim_core
  LABELS heads)
add_dependencies(test_onnx_cli cpsim)
