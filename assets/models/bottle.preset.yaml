# cpsim synthetic-network preset (docs/formats.md, docs/synthetic-network.md).
# Use: --heads synthetic:FILE
format: cpsim-synthetic-preset
version: 1
description: "calibrated against assets/models/bottle.onnx (input 192x256) on 200 frames of scene bottle, seed 7101"
parameters:
  miss_base: 0.004467  # fitted, n = 240 (closed form 0.004518)
  miss_occluded: 0.7315  # fitted, n = 33 (closed form 0.4718)
  miss_truncated: 0  # fitted, n = 15 (closed form 0)
  miss_small: 0  # fitted, n = 9 (closed form 0)
  small_size: 8  # not measured: a shape setting the measurement is conditioned on, not fitted
  score_mean: 0.7356  # fitted, n = 236 (closed form 0.735)
  score_occluded: 0.8669  # fitted, n = 17 (closed form 0.7856)
  score_sigma: 0.1459  # fitted, n = 236 (closed form 0.1406)
  score_min: 0.02  # not measured: a shape setting the measurement is conditioned on, not fitted
  center_sigma: 0.4815  # fitted, n = 236 (closed form 0.4947)
  wh_sigma: 0.1526  # fitted, n = 236 (closed form 0.1496)
  disp_sigma: 0.1209  # fitted, n = 236 (closed form 0.1205)
  vertex_sigma: 1.469  # fitted, n = 835 (closed form 1.401)
  vertex_score_mean: 0.3412  # fitted, n = 835 (closed form 0.3428)
  vertex_score_sigma: 0.06823  # fitted, n = 835 (closed form 0.06812)
  missing_base: 0.1529  # fitted, n = 1042 (closed form 0.1953)
  missing_occluded: 0.1609  # fitted, n = 28 (closed form 0.1568)
  missing_self_occluded: 0  # fitted, n = 142 (closed form 0)
  missing_unsupported: 0  # not measured: every corner is unsupported: set to 0, missing_base holds its rate
  outside_peak: 0.1  # not measured: too few samples in the calibration frames
  weak_factor: 0.6  # not measured: too few samples in the calibration frames
  dims_sigma: 0.08836  # fitted, n = 236 (closed form 0.0903)
  dims_thin_power: 0.5  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip: 0.4534  # fitted, n = 236 (closed form 0.4576)
  yaw_flip_tolerance: 0.15  # not measured: a shape setting the measurement is conditioned on, not fitted
  yaw_flip_heatmap: 0.1962  # fitted, n = 108 (closed form 0.1852)
  fp_rate: 0.2388  # fitted, n = 200 (closed form 0.2)
  fp_near_object: 0.7925  # fitted, n = 40 (closed form 0.7926)
  fp_score_min: 0  # fitted, n = 40 (closed form 0)
  fp_score_max: 0.6191  # fitted, n = 40 (closed form 0.6323)
  heatmap_noise: 0.00472  # fitted, n = 200 (closed form 0.004814)
uncertainty:  # standard errors of the fitted parameters
  miss_base: 0.005037
  miss_occluded: 0.2849
  miss_truncated: 0.01514
  miss_small: 0.02611
  score_mean: 0.01058
  score_occluded: 0.1231
  score_sigma: 0.01121
  center_sigma: 0.03389
  wh_sigma: 0.01609
  disp_sigma: 0.006551
  vertex_sigma: 0.05819
  vertex_score_mean: 0.002636
  vertex_score_sigma: 0.001758
  missing_base: 0.01392
  missing_occluded: 0.1235
  missing_self_occluded: 0.007485
  dims_sigma: 0.003286
  yaw_flip: 0.03626
  yaw_flip_heatmap: 0.04179
  fp_rate: 0.03536
  fp_near_object: 0.2319
  fp_score_min: 0.05843
  fp_score_max: 0.05843
  heatmap_noise: 0.0002197
