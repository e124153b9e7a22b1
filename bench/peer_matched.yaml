# The scene matched to Blender Cycles (tools/bench-peer writes the Blender half,
# peer_blender.py; bench_dataset's BM_Peer* benchmarks render this file).
# Do not change it without changing the Blender script in tools/bench-peer.
version: 1
name: peer_matched
category: cereal_box
seed: 7
image:
  width: 512
  height: 512
targets:
  count: [1, 1]
distractors:
  count: [1, 1]
  category_probability: 0.0
  primitives: [cylinder]
  occluder_probability: 0.0
ground:
  enabled: true
  material:
    textures: {none: 1}
backdrop:
  enabled: false
materials:
  textures: {none: 1}
lights:
  count: [1, 1]
  types: {directional: 1}
  angular_radius_deg: [0, 0]
environment:
  map_probability: 0.0
  color_value: [0, 0]
render:
  samples_per_pixel: 4
  shadows: true
  light_samples: 1
