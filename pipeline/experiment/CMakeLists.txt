# pipeline/experiment: the ablation engine (grids, sweeps, their metrics) and
# the regression golden files, on opened datasets (no rendering).
cpsim_add_library(cpsim_experiment
  SOURCES
    ablation_metrics.cc
    sweeps.cc
    ablation.cc
    golden.cc
  PUBLIC_DEPS
    cpsim_infer
    cpsim_eval
    cpsim_core
)
