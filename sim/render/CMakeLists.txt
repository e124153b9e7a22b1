# sim/render: the Embree 3 renderer (docs/rendering.md). Depends on the
# header-only contract sim/scene/scene_instance.h, not on cpsim_scene.
cpsim_add_library(cpsim_render
  SOURCES
    demo_scene.cc
    embree_device.cc
    renderer.cc
    sampling.cc
    tessellate.cc
    texture.cc
    validate.cc
  PUBLIC_DEPS
    cpsim_core
    embree
)
# The shading loops run over 16-lane arrays: let GCC vectorise them at -O2
# (its default "very cheap" cost model leaves most alone). This changes no
# result: without -ffast-math nothing is reassociated, the x86-64 baseline has
# no FMA to contract into, so each lane computes the same IEEE operations as
# scalar code; -fno-math-errno only drops
# the errno write of sqrt and -fno-trapping-math lets both sides of a select be
# computed (floating-point exception flags are never read).
target_compile_options(cpsim_render PRIVATE -fvect-cost-model=dynamic -fno-math-errno -fno-trapping-math)
