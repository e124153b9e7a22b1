# tests/scene: scene files, category models, sampler, geometry, assets.
cpsim_add_test(test_scene
  SOURCES
    test_assets.cc
    test_categories.cc
    test_geometry.cc
    test_sampler.cc
    test_scene_file.cc
  DEPS cpsim_scene cpsim_core yaml-cpp opencv_imgcodecs
  LABELS scene)
# test_assets runs the asset generator and compares with assets/.
add_dependencies(test_scene make_assets)
