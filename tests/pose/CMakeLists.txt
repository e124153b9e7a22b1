cpsim_add_test(test_pose
  SOURCES
    test_lifting.cc
    test_pnp.cc
    test_pose_solver.cc
    test_scale.cc
  DEPS cpsim_pose opencv_calib3d opencv_core
  LABELS pose)

# Oracle heads -> decoder -> PoseSolver for every strategy on square and
# non-square images, letterbox and stretch (issue 4).
cpsim_add_test(test_oracle_pose
  SOURCES test_oracle_pose.cc
  DEPS cpsim_pose cpsim_decode cpsim_heads
  LABELS pose)
