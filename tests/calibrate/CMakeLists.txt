# Calibration of the synthetic network (pipeline/calibrate): known-answer
# recovery, planted errors, preset files (links cpsim_calibrate only).
cpsim_add_test(test_calibrate
  SOURCES test_calibrate.cc
  DEPS cpsim_calibrate
  LABELS calibrate)
