cpsim_add_test(test_dataset
  SOURCES
    test_export.cc
    test_dataset.cc
  DEPS cpsim_dataset
  LABELS dataset)
