# cpsim synthetic-network preset (docs/formats.md, docs/synthetic-network.md).
# Use: --heads synthetic:FILE
format: cpsim-synthetic-preset
version: 1
description: "calibrated against assets/models/mug.onnx (input 192x256) on 200 frames of scene mug, seed 7101"
parameters:
  miss_base: 0.01103  # fitted, n = 204 (closed form 0.01471)
  miss_occluded: 0  # fitted, n = 9 (closed form 0)
  miss_truncated: 0.3  # not measured: too few samples in the calibration frames
  miss_small: 0.3  # not measured: too few samples in the calibration frames
  small_size: 8  # not measured: a shape setting the measurement is conditioned on, not fitted
  score_mean: 0.6688  # fitted, n = 201 (closed form 0.6696)
  score_occluded: 0.2925  # fitted, n = 6 (closed form 0.3642)
  score_sigma: 0.1679  # fitted, n = 201 (closed form 0.1618)
  score_min: 0.02  # not measured: a shape setting the measurement is conditioned on, not fitted
  center_sigma: 0.8243  # fitted, n = 201 (closed form 0.849)
  wh_sigma: 0.1173  # fitted, n = 201 (closed form 0.1182)
  disp_sigma: 0.07868  # fitted, n = 201 (closed form 0.07977)
  vertex_sigma: 1.854  # fitted, n = 1056 (closed form 1.743)
  vertex_score_mean: 0.2662  # fitted, n = 1056 (closed form 0.2807)
  vertex_score_sigma: 0.08344  # fitted, n = 1056 (closed form 0.07212)
  missing_base: 0.1776  # fitted, n = 1585 (closed form 0.3325)
  missing_occluded: 0.1232  # fitted, n = 15 (closed form 0.201)
  missing_self_occluded: 0  # fitted, n = 223 (closed form 0)
  missing_unsupported: 0  # not measured: every corner is unsupported: set to 0, missing_base holds its rate
  outside_peak: 0.1  # not measured: too few samples in the calibration frames
  weak_factor: 0.6  # not measured: too few samples in the calibration frames
  dims_sigma: 0.08192  # fitted, n = 201 (closed form 0.08008)
  dims_thin_power: 0.5  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip: 0.1  # not measured: too few samples in the calibration frames
  yaw_flip_tolerance: 0.15  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip_heatmap: 0.5  # not measured: too few samples in the calibration frames
  fp_rate: 0.1775  # fitted, n = 200 (closed form 0.14)
  fp_near_object: 0.4026  # fitted, n = 28 (closed form 0.5258)
  fp_score_min: 0  # fitted, n = 28 (closed form 0.05868)
  fp_score_max: 0.5706  # fitted, n = 28 (closed form 0.568)
  heatmap_noise: 0.004232  # fitted, n = 200 (closed form 0.004348)
uncertainty:  # standard errors of the fitted parameters
  miss_base: 0.009422
  miss_occluded: 0.01753
  score_mean: 0.01292
  score_occluded: 0.2484
  score_sigma: 0.008345
  center_sigma: 0.06986
  wh_sigma: 0.008114
  disp_sigma: 0.004012
  vertex_sigma: 0.04461
  vertex_score_mean: 0.002481
  vertex_score_sigma: 0.001632
  missing_base: 0.01329
  missing_occluded: 0.2163
  missing_self_occluded: 0.00231
  dims_sigma: 0.003158
  fp_rate: 0.02958
  fp_near_object: 0.5302
  fp_score_min: 0.04912
  fp_score_max: 0.04912
  heatmap_noise: 0.0001985
