cpsim_add_test(test_heads
  SOURCES
    test_letterbox.cc
    test_oracle.cc
    test_npy.cc
    test_onnx.cc
    test_synthetic.cc
    test_head_source.cc
  DEPS cpsim_heads
  LABELS heads)
