#include <gtest/gtest.h>

#include <set>

#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "tests/testing/matchers.h"

namespace cpsim {
namespace {

// The table of docs/reference.md#keypoint-order, written out independently of the index formula.
const int kSigns[9][3] = {{0, 0, 0},   {-1, -1, -1}, {-1, -1, 1}, {-1, 1, -1}, {-1, 1, 1},
                          {1, -1, -1}, {1, -1, 1},   {1, 1, -1},  {1, 1, 1}};

TEST(Cuboid, KeypointOrderMatchesSignTable) {
  const Vec3 dims(2.0, 3.0, 5.0);
  const Keypoints3 kps = CuboidKeypoints(dims);
  for (int i = 0; i < 9; ++i) {
    const Vec3 expected(kSigns[i][0] * dims.x() / 2, kSigns[i][1] * dims.y() / 2,
                        kSigns[i][2] * dims.z() / 2);
    EXPECT_TRUE(testing::VecNear(kps[i], expected, 0.0)) << "keypoint " << i;
  }
}

TEST(Cuboid, SignRuleIndex) {
  for (int i = 1; i < 9; ++i) {
    EXPECT_EQ(CornerKeypointIndex(kSigns[i][0] > 0, kSigns[i][1] > 0, kSigns[i][2] > 0), i);
  }
}

TEST(Cuboid, EdgesRunAlongTheirAxis) {
  const Keypoints3 kps = CuboidKeypoints(Vec3(2.0, 3.0, 5.0));
  const double lengths[3] = {2.0, 3.0, 5.0};
  std::set<std::pair<int, int>> seen;
  for (int e = 0; e < 12; ++e) {
    const int axis = e / 4;
    const auto& edge = kCuboidEdges[e];
    const Vec3 d = kps[edge[1]] - kps[edge[0]];
    EXPECT_NEAR(d[axis], lengths[axis], 1e-15) << "edge " << e;  // positive direction along its axis
    EXPECT_NEAR(d.norm(), lengths[axis], 1e-15);
    seen.insert({edge[0], edge[1]});
  }
  EXPECT_EQ(seen.size(), 12u);
}

TEST(Cuboid, FacesLieOnTheirPlanesAndAreCyclic) {
  const Keypoints3 kps = UnitCuboidKeypoints();
  // +x, -x, +y, -y, +z, -z.
  const int axis[6] = {0, 0, 1, 1, 2, 2};
  const double sign[6] = {1, -1, 1, -1, 1, -1};
  for (int f = 0; f < 6; ++f) {
    for (int c = 0; c < 4; ++c) EXPECT_DOUBLE_EQ(kps[kCuboidFaces[f][c]][axis[f]], 0.5 * sign[f]);
    // Consecutive corners share an edge (differ in exactly one coordinate).
    for (int c = 0; c < 4; ++c) {
      const Vec3 d = kps[kCuboidFaces[f][(c + 1) % 4]] - kps[kCuboidFaces[f][c]];
      EXPECT_DOUBLE_EQ(d.cwiseAbs().sum(), 1.0) << "face " << f;
    }
  }
  // Top face {3,7,8,4} (docs/reference.md, Keypoint order item 4).
  EXPECT_EQ(kCuboidFaces[2], (std::array<int, 4>{3, 7, 8, 4}));
}

TEST(Cuboid, FlipPermutationMirrorsX) {
  const Keypoints3 kps = CuboidKeypoints(Vec3(1.0, 2.0, 3.0));
  for (int i = 0; i < 9; ++i) {
    const Vec3 mirrored(-kps[i].x(), kps[i].y(), kps[i].z());
    EXPECT_TRUE(testing::VecNear(kps[kFlipPermutation[i]], mirrored, 0.0)) << i;
  }
}

TEST(Cuboid, RelativeDims) {
  EXPECT_TRUE(testing::VecNear(RelativeDims(Vec3(0.2, 0.4, 0.1)), Vec3(0.5, 1.0, 0.25), 1e-15));
}

TEST(Cuboid, FitBoxRecoversPose) {
  Box3 box;
  box.dims = Vec3(0.3, 0.5, 0.2);
  box.target_from_box = Rigid3(AxisAngle(Vec3(1, 2, 3), 1.1), Vec3(0.1, -0.2, 2.0));
  const Box3 fit = FitBox(box.Keypoints());
  EXPECT_TRUE(testing::VecNear(fit.dims, box.dims, 1e-12));
  EXPECT_TRUE(testing::PosesNear(fit.target_from_box, box.target_from_box, 1e-9, 1e-12));
}

TEST(Cuboid, ProjectKeypoints) {
  const Intrinsics k{100, 100, 50, 50, 100, 100};
  Box3 box;
  box.dims = Vec3(1, 1, 1);
  box.target_from_box = Rigid3(Eigen::Quaterniond::Identity(), Vec3(0, 0, 10));
  const Keypoints2 px = ProjectKeypoints(k, box.Keypoints());
  EXPECT_TRUE(testing::VecNear(px[0], Vec2(50, 50), 1e-12));
  // Corner 8 (+,+,+) at (0.5, 0.5, 10.5): 100 * 0.5 / 10.5 + 50.
  EXPECT_TRUE(testing::VecNear(px[8], Vec2(50 + 50 / 10.5, 50 + 50 / 10.5), 1e-12));
}

}  // namespace
}  // namespace cpsim
