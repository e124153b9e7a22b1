// Tessellation of the analytic primitives of sim/scene/scene_instance.h into
// triangle meshes for Embree (docs/rendering.md, "Tessellation").
//
// Every vertex lies on the analytic surface (to float rounding) and carries the
// analytic unit normal there, so curved surfaces shade smoothly. Because the
// vertices are on the surface, every triangle lies inside the convex hull of
// the surface and hence inside the primitive's analytic bounding box: a
// silhouette never exceeds the exact cuboid. For the convex primitives (box,
// cylinder, frustum/cone, sphere, capsule) the mesh lies inside the solid; the
// torus is the one non-convex primitive, whose chords on the hole side lie up
// to the stated deviation outside its tube (still inside its bounding box).
//
// Maximum distance from a point of the mesh to the analytic surface, with n
// segments around a full circle (n a multiple of 4, so the extreme points along
// the local x and z axes are vertices and the mesh's bounding box equals the
// analytic one):
//   box, quad, mesh:        0 (exact)
//   cylinder:               r (1 - cos(pi/n))
//   frustum / cone:         max(r_bottom, r_top) (1 - cos(pi/n))
//   sphere, capsule:        r sin^2(pi/n)   (UV sphere with n/2 latitude bands;
//                                            the bound is attained at the equator)
//   torus:                  (R + r)(1 - cos(pi/n_u)) + r (1 - cos(pi/n_v))
// The renderer chooses n per primitive so that the bound is at most
// TessellationOptions::max_deviation, unless max_segments caps it; the bound
// actually achieved is returned in TessellatedMesh::max_deviation.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

struct TessellationOptions {
  // Largest allowed distance between the mesh and the analytic surface, metres.
  double max_deviation = 2e-4;
  // Fewest segments around a full circle (rounded up to a multiple of 4).
  int min_segments = 12;
  // Most segments around a full circle (caps the triangle count of large primitives).
  int max_segments = 512;

  // Throws InputError naming the violated option.
  void Check() const;
};

// Which surface of a primitive a triangle belongs to; selects the image
// texture projection (docs/rendering.md, "Textures").
enum class SurfacePart : std::uint8_t {
  kCurved = 0,     // cylinder/frustum/capsule side, sphere, torus: cylindrical about local y
  kCapTop = 1,     // +y cap or the quad: planar top view (local x, z)
  kCapBottom = 2,  // -y cap: planar bottom view
  kBoxPosX = 3,    // box faces: planar on the face
  kBoxNegX = 4,
  kBoxPosY = 5,
  kBoxNegY = 6,
  kBoxPosZ = 7,
  kBoxNegZ = 8,
  kMesh = 9,  // triangle mesh: mesh uv if present, else planar top view
};

struct TessellatedMesh {
  // Vertex positions in the primitive's local frame (mesh: after mesh_scale), metres.
  std::vector<Eigen::Vector3f> positions;
  // Unit vertex normals (analytic), local frame; empty for a mesh without
  // normals (then the face normal is used).
  std::vector<Eigen::Vector3f> normals;
  // Per-vertex texture coordinates (meshes with uvs only), else empty.
  std::vector<Eigen::Vector2f> uvs;
  // Vertex indices, counter-clockwise seen from outside: (v1 - v0) x (v2 - v0)
  // points out of the surface (for meshes: as given).
  std::vector<std::array<std::uint32_t, 3>> triangles;
  // One SurfacePart per triangle.
  std::vector<SurfacePart> parts;
  // Bound on the distance from the mesh to the analytic surface, metres.
  double max_deviation = 0.0;
  // Segments around a full circle used (0 for box, quad and mesh).
  int segments = 0;
  // Analytic bounding box of the primitive in its local frame.
  Eigen::AlignedBox3d local_bounds;
};

// Segments around a full circle of radius `radius` so that the chord sagitta
// radius (1 - cos(pi/n)) is at most `max_deviation`; a multiple of 4 in
// [min_segments, max_segments].
int CircleSegments(double radius, double max_deviation, const TessellationOptions& options);
// Segments for a UV sphere so that radius sin^2(pi/n) <= max_deviation.
int SphereSegments(double radius, double max_deviation, const TessellationOptions& options);

// Analytic bounding box of a primitive in its local frame (mesh: of its scaled vertices).
Eigen::AlignedBox3d PrimitiveLocalBounds(const Primitive& primitive);

// Tessellates one primitive in its local frame. The primitive must be valid
// (the renderer validates the scene first; see ValidateSceneInstance).
TessellatedMesh Tessellate(const Primitive& primitive, const TessellationOptions& options);

}  // namespace cpsim::sim
