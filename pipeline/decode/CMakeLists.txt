# pipeline/decode: CenterPose keypoint decoding, strategies and soft-NMS (docs/decoding.md).
cpsim_add_library(cpsim_decode
  SOURCES
    peaks.cc
    soft_nms.cc
    decoder.cc
    tao_rows.cc
  PUBLIC_DEPS
    cpsim_heads
)
# The 3x3 max filter of peak extraction is the decoder's hot loop: let GCC
# vectorise it at -O2 (max is exact, so results are bit-identical).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(peaks.cc PROPERTIES COMPILE_OPTIONS "-fvect-cost-model=dynamic")
endif()
