// A fixed, hand-built SceneInstance exercising every primitive type, texture
// and light of the renderer: a table-top with a mug (cylinder + torus handle),
// a bottle (cylinder + frustum + capsule cap), a cereal box with an image
// label, a noise-textured ball, a cone, a capsule, a mesh tetrahedron and a
// backdrop quad, under a soft directional key light, a spherical point light,
// an area light and a uniform environment. Used by the benchmark
// (bench/bench_render.cc), the preview tool and the determinism tests.
#pragma once

#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

// Camera: fx = fy = 0.9375 width, principal point at the image centre
// ((W - 1)/2, (H - 1)/2), about 1.1 m from the table centre, 35 degrees down.
SceneInstance DemoScene(int width = 640, int height = 480);

}  // namespace cpsim::sim
