// Exact analytic geometry of the primitives of scene_instance.h: axis-aligned
// bounds, unsigned distance to the surface, and the placement helpers the
// category models use.
//
// Frames: a Primitive lives in its local frame (conventions in scene_instance.h)
// and is placed in the object (cuboid) frame by `object_from_primitive`; every
// function here takes and returns object-frame quantities, metres.
//
// Exact bounds (closed forms; R = rotation of object_from_primitive, a = R e_y the
// primitive's axis in the object frame, s_i = sqrt(1 - a_i^2) the length of the
// projection of a unit disk of normal a onto object axis i):
//   box       half extent_i = sum_j |R_ij| h_j
//   sphere    r
//   cylinder  hh |a_i| + r s_i          (segment  (+) disk, Minkowski sum)
//   capsule   hh |a_i| + r              (segment  (+) ball)
//   torus     R s_i + r                 (circle   (+) ball)
//   frustum   max/min of the support of its two end disks:
//             max_i = max(-hh a_i + r0 s_i, hh a_i + r1 s_i),
//             min_i = min(-hh a_i - r0 s_i, hh a_i - r1 s_i)   (convex hull of two disks)
//   quad      |R_i0| hx + |R_i2| hz
//   mesh      bounds of the placed, scaled vertices (exact for the mesh)
// These are the tight bounds of the analytic solids (a face, a rim point or a
// tube point attains each one), not conservative boxes.
#pragma once

#include <string>
#include <vector>

#include "pipeline/core/rigid3.h"
#include "pipeline/core/types.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

// Axis-aligned box [min, max]; default-constructed it is empty (min > max).
struct Aabb {
  Vec3 min = Vec3::Constant(1e300);
  Vec3 max = Vec3::Constant(-1e300);

  bool Empty() const { return !(min.x() <= max.x() && min.y() <= max.y() && min.z() <= max.z()); }
  Vec3 Center() const { return 0.5 * (min + max); }
  Vec3 Size() const { return max - min; }
  void Extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void Extend(const Aabb& b) {
    min = min.cwiseMin(b.min);
    max = max.cwiseMax(b.max);
  }
  std::string ToString() const;
};

// Exact axis-aligned bounds of a placed primitive in the object frame (closed
// forms above). A kMesh without a mesh has empty bounds.
Aabb PrimitiveBounds(const Primitive& primitive);

// Union of PrimitiveBounds over parts (the exact cuboid of an object built from them).
Aabb PartsBounds(const std::vector<Primitive>& parts);

// Unsigned Euclidean distance from an object-frame point to the primitive's
// surface (exact for every type):
//   box, capped cylinder, capped frustum: the boundary of the solid, caps included;
//   sphere, capsule, torus: their closed surfaces;
//   quad: the rectangle (a surface without thickness);
//   mesh: brute force over the scaled triangles (closed or not).
// Solids of revolution (cylinder, frustum, capsule, torus) reduce exactly to the
// 2D distance in the (radial, axial) half plane to the profile curve, since the
// nearest surface point lies in the meridian plane of the query point.
double PrimitiveSurfaceDistance(const Primitive& primitive, const Vec3& p_object);

// Distance from an object-frame point to the union of the object's part surfaces,
// min over parts of PrimitiveSurfaceDistance. For a point outside every part (or
// on the object's outer surface) this is exactly the distance to the object's
// surface; a point inside a part also gets the distance to the nearest part
// surface, including surface patches buried in another part (a lower bound on
// the distance to the outer surface). Cuboid corners never lie inside a part (a
// part's interior lies inside the cuboid's interior), so the dataset writer's
// "corner lies on the object's surface" flag is exact with this function.
double SurfaceDistance(const ObjectInstance& object, const Vec3& p_object);

// True iff the object-frame point lies inside (or on) at least one solid part
// (box, cylinder, frustum, sphere, torus, capsule; quads and meshes have no inside).
bool InsideSolidPart(const ObjectInstance& object, const Vec3& p_object);

// A rotation taking the local +y axis to the unit vector `axis` (the shortest
// arc; a half turn about x when axis = -y).
Eigen::Quaterniond RotationFromYTo(const Vec3& axis);

// Placement of an axis-y primitive (cylinder, capsule) whose axis runs from
// `from` to `to`: rotation takes +y to (to - from)/|to - from|, translation is
// the midpoint. Use half_height = |to - from| / 2. Requires from != to.
Rigid3 SegmentPlacement(const Vec3& from, const Vec3& to);

// Applies target_from_object to every part's placement (rigid motion of the whole part set).
void TransformParts(const Rigid3& target_from_object, std::vector<Primitive>* parts);

// Scales every part uniformly about the object origin by `factor` > 0: positions,
// half extents, radii, heights and mesh scales (the result is the similar object).
void ScaleParts(double factor, std::vector<Primitive>* parts);

// True iff the interiors of two oriented boxes (centred frames, full sizes `dims`)
// intersect: the separating-axis test over the 15 candidate axes (3 + 3 face
// normals, 9 edge cross products; Gottschalk, Lin, Manocha, "OBBTree", SIGGRAPH
// 1996). Touching boxes do not overlap. `margin` >= 0 grows both boxes by that
// distance on every side first.
bool OrientedBoxesOverlap(const Rigid3& world_from_a, const Vec3& dims_a, const Rigid3& world_from_b,
                          const Vec3& dims_b, double margin = 0.0);

// True iff world point p lies inside the oriented box grown by margin.
bool PointInBox(const Rigid3& world_from_box, const Vec3& dims, const Vec3& p_world, double margin = 0.0);

}  // namespace cpsim::sim
