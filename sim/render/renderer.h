// The Embree 3 renderer: one frame of a SceneInstance to RGB, depth, instance
// ids and normals, plus the ground-truth ray queries the dataset writer uses
// (docs/rendering.md).
//
// Frames and units: world frame of the SceneInstance (metres, y up); the
// camera is the frame's pinhole with cam_from_world, OpenCV camera frame (x
// right, y down, z forward), and the pixel convention of pipeline/core/camera.h:
// the centre of pixel (col, row) = (0, 0) is at image coordinate (0, 0), pixel
// (c, r) covers [c - 1/2, c + 1/2] x [r - 1/2, r + 1/2]. The ray through image
// coordinate (x, y) has camera-frame direction ((x - cx)/fx, (y - cy)/fy, 1).
//
// Radiometry (the units of scene_instance.h): pixel values before exposure are
// outgoing radiance in linear RGB; a Lambert surface of albedo a under
// irradiance E shows a E / pi. Direct lighting only (no interreflection).
//
// Usage:
//   RenderScene scene(instance, options);   // validates, tessellates, builds the BVHs
//   RenderedFrame frame = scene.Render();   // parallel over tiles
//   HitResult hit = scene.FirstHit(origin, direction, t_max);
//   AloneResult alone = scene.RenderAlone(object_index, {x0, y0, x1, y1});
// A RenderScene is immutable after construction; every query is const and
// thread-safe.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "pipeline/core/types.h"
#include "sim/render/tessellate.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

struct RenderOptions {
  // Rendering threads (0 = all hardware threads). Output does not depend on it.
  int threads = 0;
  // Tessellation of curved primitives (deviation bound, segment limits).
  TessellationOptions tessellation;
  // Side of the square tiles the frame is split into, pixels (a multiple of 4 in [4, 256]).
  int tile_size = 16;
  // Trace primary and shadow rays as 16-wide Embree packets (rtcIntersect16 /
  // rtcOccluded16) instead of one ray at a time (rtcIntersect1 / rtcOccluded1).
  bool packets = true;
  // Embree RTC_SCENE_FLAG_ROBUST: no traversal shortcuts that lose accuracy.
  bool robust = true;
  // Embree BVH build quality: 0 low, 1 medium, 2 high.
  int build_quality = 1;
  // Trace only the pixel-centre rays (depth, ids, normals, visible counts);
  // rgb is left empty. What a ground-truth-only pass needs.
  bool geometry_only = false;
  // With geometry_only: trace the pixel-centre rays only in the 4 x 4 pixel
  // blocks whose rays' cone (one pixel of slack) meets the bounding box of
  // some object's geometry. Every other pixel reads as nothing hit (depth
  // +inf, id 0, normal 0). The traced blocks are the same
  // packets as the full pass, so visible_pixels and every pixel that shows an
  // object are those of the full pass, bit for bit; depth and the ids of
  // background pixels are not. What the annotation of a frame without images
  // needs (its visible counts and modal boxes).
  bool object_pixels_only = false;
  // Also return the linear radiance per pixel (RenderedFrame::linear_rgb),
  // before blur, exposure and noise.
  bool write_linear = false;
  // Offset of shadow-ray origins along the geometric normal, metres (avoids
  // self-intersection; also shortens shadow rays to point and area lights).
  double shadow_bias = 1e-4;

  // Throws InputError naming the violated option.
  void Check() const;
};

// Counters of one Render() call (deterministic).
struct RenderStats {
  long long pixel_centre_rays = 0;  // one per pixel (depth, ids, normals)
  long long camera_rays = 0;        // samples_per_pixel per pixel (shading)
  long long shadow_rays = 0;        // light and environment shadow rays
};

struct RenderedFrame {
  int width = 0;
  int height = 0;
  // 8-bit sRGB, row-major, 3 bytes (R, G, B) per pixel (empty with RenderOptions::geometry_only).
  std::vector<std::uint8_t> rgb;
  // Camera-frame z (metres, along the optical axis) of the first hit of the ray
  // through the pixel centre; +inf where nothing is hit.
  std::vector<float> depth;
  // ObjectInstance::instance_id of that first hit; 0 for background geometry or nothing.
  std::vector<std::uint32_t> instance_id;
  // Unit shading normal of that hit in the camera frame, facing the camera
  // (x, y, z per pixel); (0, 0, 0) where nothing is hit. Empty unless
  // RenderSettings::write_normals.
  std::vector<float> normals;
  // Linear radiance per pixel (R, G, B), mean over the samples, before blur,
  // exposure and noise. Empty unless RenderOptions::write_linear.
  std::vector<float> linear_rgb;
  // Per object (index into SceneInstance::objects): pixels whose id is that object's.
  std::vector<long long> visible_pixels;
  RenderStats stats;

  size_t PixelIndex(int x, int y) const { return static_cast<size_t>(y) * width + x; }
  Vec3 LinearAt(int x, int y) const;  // requires linear_rgb
};

// Result of a single-ray query.
struct HitResult {
  bool hit = false;
  int instance_id = 0;       // of the hit object; 0 = background geometry (or no hit)
  int object_index = -1;     // index into SceneInstance::objects; -1 = background or no hit
  int primitive_index = -1;  // index into that object's parts (or SceneInstance::background)
  double t = std::numeric_limits<double>::infinity();  // distance from the origin, metres
  Vec3 point = Vec3::Zero();                           // world frame
  Vec3 normal = Vec3::Zero();  // unit shading normal, world frame, facing the ray origin
};

// A pixel region [x0, x1) x [y0, y1) in pixel indices; may extend beyond the image.
struct PixelRegion {
  int x0 = 0;
  int y0 = 0;
  int x1 = 0;
  int y1 = 0;
  long long Pixels() const { return x1 > x0 && y1 > y0 ? static_cast<long long>(x1 - x0) * (y1 - y0) : 0; }
};

// Result of RenderAlone: the pixel-centre rays of a region traced against one
// object alone.
struct AloneResult {
  long long hit_pixels = 0;           // pixels of the region whose centre ray hits the object
  long long hit_pixels_in_image = 0;  // of those, pixels inside [0, W) x [0, H)
  // Inclusive pixel-index bounds of the hit pixels (meaningless when hit_pixels == 0).
  int x_min = 0;
  int y_min = 0;
  int x_max = -1;
  int y_max = -1;
  bool Any() const { return hit_pixels > 0; }
  // Bounds as a Box2 of pixel-centre coordinates [x_min, x_max] x [y_min, y_max]
  // (an empty Box2 when nothing is hit).
  Box2 Bounds() const;
};

// Geometry statistics of a built scene.
struct SceneGeometryStats {
  long long triangles = 0;
  double max_deviation = 0.0;  // largest tessellation deviation bound over all primitives, metres
};

// Validates a SceneInstance; throws InputError naming the scene (source
// "scene '<name>' frame <index>") and the offending key (for example
// "objects[2].parts[0].radius") with what was expected.
void ValidateSceneInstance(const SceneInstance& scene);

class RenderScene {
 public:
  // Validates the instance (ValidateSceneInstance) and the options, tessellates
  // every primitive and builds the Embree scenes: one per object and one for
  // the background (instance id 0), each instanced into the top-level scene,
  // plus one single-instance top-level scene per object for RenderAlone.
  RenderScene(const SceneInstance& scene, const RenderOptions& options = {});
  ~RenderScene();
  RenderScene(RenderScene&&) noexcept;
  RenderScene& operator=(RenderScene&&) noexcept;
  RenderScene(const RenderScene&) = delete;
  RenderScene& operator=(const RenderScene&) = delete;

  // Renders the frame (RenderSettings of the instance). Deterministic: equal
  // inputs give identical bytes whatever RenderOptions::threads.
  RenderedFrame Render() const;

  // First surface hit along origin + t * direction/|direction| for t in
  // (0, t_max] (metres); direction need not be unit, must be non-zero.
  HitResult FirstHit(const Vec3& origin_world, const Vec3& direction_world,
                     double t_max = std::numeric_limits<double>::infinity()) const;
  // The same against one object alone (object_index into SceneInstance::objects).
  HitResult FirstHitAlone(int object_index, const Vec3& origin_world, const Vec3& direction_world,
                          double t_max = std::numeric_limits<double>::infinity()) const;

  // Traces the pixel-centre rays of `region` (the same rays as Render's depth
  // and id pass, bit for bit) against object `object_index` alone. Throws
  // InputError for a bad index or a region of more than kMaxImagePixels pixels.
  AloneResult RenderAlone(int object_index, const PixelRegion& region) const;

  // World-frame ray through image coordinate (x, y): origin = camera centre,
  // direction with camera-frame z = 1 (so t along it is the depth).
  void CameraRay(double x, double y, Vec3* origin_world, Vec3* direction_world) const;

  const SceneInstance& scene() const;
  const RenderOptions& options() const;
  SceneGeometryStats GeometryStats() const;
  // The committed top-level Embree scene (owned by this RenderScene), for raw
  // Embree baselines in bench/bench_render.cc. Instance geometry id i is
  // object i; id NumObjects() is the background.
  RTCScene EmbreeTopLevelScene() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace cpsim::sim
