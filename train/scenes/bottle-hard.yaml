# Harder held-out split for the bottle model (docs/training.md): the built-in scene "bottle" with more
# and closer occluders, other lights (point and area only, a wider irradiance range) and an
# environment map in every frame.
# Every key not written here takes its default (docs/scene-format.md); the
# resolved scene (cpsim writes it next to each dataset) lists them all.
version: 1
category: bottle
seed: 0
image:
  width: 600
  height: 800
  fx: 663.03
  fy: 663.03
  cx: 300.28
  cy: 395.00
shape:
  body_radius: [0.025, 0.05]
  body_height: [0.10, 0.22]
camera:
  mode: orbit
  azimuth_deg: [0, 360]
  elevation_deg: [10, 70]
  height_fraction: [0.2, 0.6]
  center_jitter: 0.1
  sequence:
    frames: 30
    azimuth_span_deg: [90, 180]
targets:
  count: [1, 2]
distractors:
  count: [2, 5]
  category_probability: 0.5
  categories: [cup, book, camera, cereal_box]
  occluder_probability: 0.9
  max_occlusion: 0.7
ground:
  enabled: true
  half_size: 6.0
backdrop:
  enabled: true
  distance: [0.5, 2.5]
lights:
  count: [1, 4]
  types: {point: 0.5, area: 0.5}
  irradiance: [1.0, 6.0]
environment:
  map_probability: 1.0
  maps: [sky.exr, studio.exr]
render:
  samples_per_pixel: 4
  shadows: true
