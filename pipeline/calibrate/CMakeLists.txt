# pipeline/calibrate: measures a real network's heads against the oracle targets
# and fits the synthetic network's error model to them (docs/calibration.md).
# No simulator dependency: no Embree, no assimp.
cpsim_add_library(cpsim_calibrate
  SOURCES
    calibrate.cc
    calibrate_datasets.cc
  PUBLIC_DEPS
    cpsim_decode
    cpsim_heads
    cpsim_core
)
