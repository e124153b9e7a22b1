# cpsim synthetic-network preset (docs/formats.md, docs/synthetic-network.md).
# Use: --heads synthetic:FILE
format: cpsim-synthetic-preset
version: 1
description: "calibrated against assets/models/mug.onnx (input 192x256) on 200 frames of scene mug, seed 7101"
parameters:
  miss_base: 0.02948  # fitted, n = 204 (closed form 0.05352)
  miss_occluded: 1  # fitted, n = 9 (closed form 1)
  miss_truncated: 0.3  # not measured: too few samples in the calibration frames
  miss_small: 0.3  # not measured: too few samples in the calibration frames
  small_size: 8  # not measured: a shape setting the measurement is conditioned on, not fitted
  score_mean: 0.6054  # fitted, n = 191 (closed form 0.6065)
  score_occluded: 0.3  # not measured: too few samples in the calibration frames
  score_sigma: 0.2071  # fitted, n = 191 (closed form 0.197)
  score_min: 0.02  # not measured: a shape setting the measurement is conditioned on, not fitted
  center_sigma: 1.165  # fitted, n = 191 (closed form 1.174)
  wh_sigma: 0.134  # fitted, n = 191 (closed form 0.1352)
  disp_sigma: 0.1109  # fitted, n = 191 (closed form 0.1121)
  vertex_sigma: 1.887  # fitted, n = 913 (closed form 1.765)
  vertex_score_mean: 0.2157  # fitted, n = 913 (closed form 0.2388)
  vertex_score_sigma: 0.07319  # fitted, n = 913 (closed form 0.05839)
  missing_base: 0.1783  # fitted, n = 1515 (closed form 0.3936)
  missing_occluded: 1  # fitted, n = 11 (closed form 0.8501)
  missing_self_occluded: 0  # fitted, n = 218 (closed form 0)
  missing_unsupported: 0  # not measured: every corner is unsupported: set to 0, missing_base holds its rate
  outside_peak: 0.1  # not measured: too few samples in the calibration frames
  weak_factor: 0.6  # not measured: too few samples in the calibration frames
  dims_sigma: 0.08845  # fitted, n = 191 (closed form 0.08649)
  dims_thin_power: 0.5  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip: 0.1  # not measured: too few samples in the calibration frames
  yaw_flip_tolerance: 0.15  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip_heatmap: 0.5  # not measured: too few samples in the calibration frames
  fp_rate: 0.2488  # fitted, n = 200 (closed form 0.2)
  fp_near_object: 0.6978  # fitted, n = 40 (closed form 0.7529)
  fp_score_min: 0  # fitted, n = 40 (closed form 0.01996)
  fp_score_max: 0.5992  # fitted, n = 40 (closed form 0.6316)
  heatmap_noise: 0.008533  # fitted, n = 200 (closed form 0.008787)
uncertainty:  # standard errors of the fitted parameters
  miss_base: 0.01815
  miss_occluded: 0.05693
  score_mean: 0.01594
  score_sigma: 0.01019
  center_sigma: 0.09115
  wh_sigma: 0.007314
  disp_sigma: 0.006745
  vertex_sigma: 0.05513
  vertex_score_mean: 0.002161
  vertex_score_sigma: 0.001804
  missing_base: 0.01409
  missing_occluded: 0.1599
  missing_self_occluded: 0.004079
  dims_sigma: 0.003499
  fp_rate: 0.03536
  fp_near_object: 0.2763
  fp_score_min: 0.04935
  fp_score_max: 0.04935
  heatmap_noise: 0.0004011
