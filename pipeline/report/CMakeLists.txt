# pipeline/report: what people look at: the HTML page, overlays and plots, and
# the ablation's tables (Markdown, JSON, CSV) and sweep plots.
cpsim_add_library(cpsim_report
  SOURCES
    ablation_report.cc
    report_html.cc
    viz.cc
  PUBLIC_DEPS
    cpsim_experiment
    cpsim_eval
    cpsim_core
    opencv_core
  PRIVATE_DEPS
    opencv_imgcodecs
    opencv_imgproc
)
