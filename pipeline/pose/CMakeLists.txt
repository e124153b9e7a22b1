# pipeline/pose: PnP, keypoint lifting, scale recovery (docs/pose.md).
cpsim_add_library(cpsim_pose
  SOURCES
    lifting.cc
    pnp.cc
    pose_result.cc
    pose_solver.cc
    scale.cc
  PUBLIC_DEPS
    cpsim_core
    Eigen3::Eigen
  PRIVATE_DEPS
    opencv_calib3d
    opencv_core
)
