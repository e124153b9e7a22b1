// Synthetic ground truth for the pose tests: seeded random boxes in front of a
// camera and their exact projections (COLMAP's SynthesizeDataset style: exact
// data first, noise as a separate step).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/random.h"
#include "pipeline/core/rigid3.h"

namespace cpsim::testing {

// A uniformly distributed rotation (normalised 4D Gaussian).
inline Eigen::Quaterniond RandomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  return q.normalized();
}

// Relative dims (x/y, 1, z/y) with ratios log-uniform in [0.3, 3].
inline Vec3 RandomRelativeDims(Rng& rng) {
  return {std::exp(rng.Uniform(std::log(0.3), std::log(3.0))), 1.0,
          std::exp(rng.Uniform(std::log(0.3), std::log(3.0)))};
}

struct SyntheticBox {
  Box3 box;            // camera frame, metric
  Keypoints3 kps_cam;  // 9 keypoints, camera frame
  Keypoints2 kps_px;   // their exact projections
};

// A box of metric height `height` and the given relative dims, random rotation,
// centre at depth in [z_min, z_max] projecting into the middle 60% of the image;
// redrawn until every corner has z >= 0.2 m.
inline SyntheticBox RandomBox(Rng& rng, const Intrinsics& k, const Vec3& relative_dims, double height,
                              double z_min = 1.5, double z_max = 6.0) {
  for (;;) {
    SyntheticBox s;
    const double z = rng.Uniform(z_min, z_max) * height;
    const double u = rng.Uniform(0.2, 0.8) * k.width;
    const double v = rng.Uniform(0.2, 0.8) * k.height;
    const Vec3 t = k.Unproject(Vec2(u, v)) * z;
    s.box.target_from_box = Rigid3(RandomRotation(rng), t);
    s.box.dims = relative_dims * height;
    s.kps_cam = s.box.Keypoints();
    bool front = true;
    for (const Vec3& p : s.kps_cam) front = front && p.z() >= 0.2;
    if (!front) continue;
    s.kps_px = ProjectKeypoints(k, s.kps_cam);
    return s;
  }
}

// The 8 corner projections (vertex order) and the 16-point interleaved list.
inline std::vector<Vec2> CornerPoints(const Keypoints2& kps) {
  std::vector<Vec2> p;
  for (int j = 0; j < kNumVertices; ++j) p.push_back(kps[j + 1]);
  return p;
}
inline std::vector<Vec2> InterleavedPoints(const Keypoints2& kps) {
  std::vector<Vec2> p;
  for (int j = 0; j < kNumVertices; ++j) {
    p.push_back(kps[j + 1]);
    p.push_back(kps[j + 1]);
  }
  return p;
}

// Relative distance |a - b| / |b|.
inline double RelativeError(const Vec3& a, const Vec3& b) { return (a - b).norm() / b.norm(); }

}  // namespace cpsim::testing
