# pipeline/heads: head tensors, the letterbox transform, the oracle encoder, the
# synthetic network, .npy and ONNX head sources (docs/heads.md).
cpsim_add_library(cpsim_heads
  SOURCES
    tensor.cc
    letterbox.cc
    heads.cc
    oracle.cc
    synthetic_network.cc
    npy_io.cc
    onnx_graph.cc
    onnx_model.cc
    tao_decoded.cc
    head_source.cc
    heads_viz.cc
  PUBLIC_DEPS
    cpsim_core
    opencv_core
    opencv_imgproc
    opencv_dnn
  PRIVATE_DEPS
    opencv_imgcodecs
    onnx_proto
    yaml-cpp
)
