cpsim_add_test(test_eval
  SOURCES
    test_ap.cc
    test_evaluator.cc
    test_iou3d.cc
    test_metrics.cc
  DEPS cpsim_eval
  LABELS eval)
