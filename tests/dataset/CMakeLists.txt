cpsim_add_test(test_dataset
  SOURCES
    test_export.cc
    test_ground_truth.cc
    test_dataset.cc
    test_in_order.cc
    test_writer.cc
  DEPS cpsim_dataset ZLIB::ZLIB opencv_core opencv_imgcodecs
  LABELS dataset)
