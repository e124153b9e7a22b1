cpsim_add_test(test_pose
  SOURCES
    test_lifting.cc
    test_pnp.cc
    test_pose_solver.cc
    test_scale.cc
  DEPS cpsim_pose opencv_calib3d opencv_core
  LABELS pose)
