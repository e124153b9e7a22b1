cpsim_add_test(test_core
  SOURCES
    test_camera.cc
    test_checksum.cc
    test_cuboid.cc
    test_frames.cc
    test_json_io.cc
    test_annotation.cc
    test_random.cc
    test_rigid3.cc
    test_exr_io.cc
    test_prediction.cc
    test_prediction_shards.cc
    test_shard.cc
    test_version.cc
  DEPS cpsim_core
  LABELS core)
