cpsim_add_test(test_cli
  SOURCES test_cli.cc
  DEPS cpsim_cli
  LABELS cli)
add_dependencies(test_cli cpsim)

cpsim_add_test(test_pipeline
  SOURCES test_pipeline.cc
  DEPS cpsim_jobs
  LABELS cli)

# Ablation grids, oracle ideals, one test per synthetic-network error term,
# determinism of the written files (docs/ablation.md).
cpsim_add_test(test_ablate
  SOURCES test_ablate.cc
  DEPS cpsim_jobs
  LABELS cli ablation)
add_dependencies(test_ablate cpsim)

# The HTML report (needs the Debian package chromium: the test fails, naming
# it, when it is missing) and cpsim run's determinism (docs/report.md).
cpsim_add_test(test_report_html
  SOURCES test_report_html.cc
  DEPS cpsim_jobs opencv_imgcodecs
  LABELS cli report)

# CI regression against tests/golden/regression.json (tools/update-golden
# regenerates it) and the `cpsim regress` command (docs/report.md).
cpsim_add_test(test_regress
  SOURCES test_regress.cc
  DEPS cpsim_jobs
  LABELS cli regression)
add_dependencies(test_regress cpsim)

# cpsim calibrate end to end: the preset file and its refusals (docs/calibration.md).
cpsim_add_test(test_calibrate_cli
  SOURCES test_calibrate_cli.cc
  DEPS cpsim_jobs
  LABELS cli calibrate)
add_dependencies(test_calibrate_cli cpsim)
