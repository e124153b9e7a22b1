cpsim_add_test(test_decode
  SOURCES
    test_fixtures.cc
    test_decode.cc
    test_synthetic_terms.cc
  DEPS cpsim_decode cpsim_heads
  LABELS decode)
