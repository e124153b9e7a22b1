# pipeline/infer: one frame end to end, heads -> decode -> PnP/lifting -> scale
# -> FramePrediction (docs/architecture.md), and the loop over a dataset's frames
# (dataset_infer: images, depth, head dumps, prediction folders). No simulator dependency: no Embree,
# no assimp.
cpsim_add_library(cpsim_infer
  SOURCES
    frame_infer.cc
    dataset_infer.cc
  PUBLIC_DEPS
    cpsim_decode
    cpsim_heads
    cpsim_pose
    cpsim_core
)
