# sim/jobs: the jobs that render and then run the pipeline: `cpsim run`,
# `cpsim ablate`, `cpsim regress` and the built-in suite they render.
cpsim_add_library(cpsim_jobs
  SOURCES
    suite.cc
    run_job.cc
    ablate_job.cc
    regress_job.cc
  PUBLIC_DEPS
    cpsim_dataset
    cpsim_experiment
    cpsim_report
    cpsim_core
)
