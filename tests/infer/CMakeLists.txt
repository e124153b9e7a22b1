# The per-frame pipeline library alone (links cpsim_infer only: no simulator).
cpsim_add_test(test_infer
  SOURCES test_frame_infer.cc
  DEPS cpsim_infer
  LABELS infer)
