# pipeline/eval: Objectron metrics, matching, AP, protocols, reports (docs/evaluation.md).
cpsim_add_library(cpsim_eval
  SOURCES
    ap.cc
    eval_options.cc
    evaluate_stored.cc
    evaluator.cc
    iou3d.cc
    matching.cc
    metrics.cc
    qhull_volume.cc
    records.cc
    report_io.cc
  PUBLIC_DEPS
    cpsim_core
  PRIVATE_DEPS
    Qhull::qhull_r
)
