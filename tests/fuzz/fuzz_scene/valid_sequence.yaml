version: 1
category: bottle
seed: 12
image: {width: 64, height: 48}
camera:
  mode: sequence
  sequence: {frames: 4, azimuth_span_deg: [10, 20]}
targets: {count: [1, 3], gap: [0.0, 0.1]}
distractors: {count: 0}
render: {samples_per_pixel: 1, shadows: false}
