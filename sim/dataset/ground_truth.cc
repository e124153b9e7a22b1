#include "sim/dataset/ground_truth.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/cuboid.h"
#include "pipeline/core/error.h"
#include "sim/scene/geometry.h"

namespace cpsim::sim {
namespace {

Plane TransformPlane(const Rigid3& target_from_source, const Plane& p) {
  Plane out;
  out.point = target_from_source * p.point;
  out.normal = (target_from_source.rotation * p.normal).normalized();
  return out;
}

// Bounds of the pixels of the id image showing each object (index by object).
std::vector<Box2> ModalBoxes(const SceneInstance& scene, const RenderedFrame& frame) {
  const size_t n = scene.objects.size();
  std::vector<int> x_min(n, frame.width), y_min(n, frame.height), x_max(n, -1), y_max(n, -1);
  // instance id -> object index.
  std::vector<int> index_of_id;
  for (size_t i = 0; i < n; ++i) {
    const auto id = static_cast<size_t>(scene.objects[i].instance_id);
    if (index_of_id.size() <= id) index_of_id.resize(id + 1, -1);
    index_of_id[id] = static_cast<int>(i);
  }
  for (int y = 0; y < frame.height; ++y) {
    const std::uint32_t* row = frame.instance_id.data() + static_cast<size_t>(y) * frame.width;
    for (int x = 0; x < frame.width; ++x) {
      const std::uint32_t id = row[x];
      if (id == 0 || id >= index_of_id.size()) continue;
      const int k = index_of_id[id];
      if (k < 0) continue;
      x_min[k] = std::min(x_min[k], x);
      x_max[k] = std::max(x_max[k], x);
      y_min[k] = std::min(y_min[k], y);
      y_max[k] = std::max(y_max[k], y);
    }
  }
  std::vector<Box2> out(n);
  for (size_t k = 0; k < n; ++k) {
    if (x_max[k] >= 0) out[k] = Box2{double(x_min[k]), double(y_min[k]), double(x_max[k]), double(y_max[k])};
  }
  return out;
}

// Bounds of the 8 projected corners (keypoints 1..8).
Box2 CornerBounds(const Keypoints2& kps) {
  Box2 b{1e300, 1e300, -1e300, -1e300};
  for (int i = 1; i < kNumKeypoints; ++i) {
    b.x_min = std::min(b.x_min, kps[i].x());
    b.x_max = std::max(b.x_max, kps[i].x());
    b.y_min = std::min(b.y_min, kps[i].y());
    b.y_max = std::max(b.y_max, kps[i].y());
  }
  return b;
}

struct AloneRegion {
  PixelRegion region;
  bool exact = false;  // the region holds the whole silhouette
};

// The region of the alone pass: the projected cuboid's bounds (one pixel of
// slack, pixel centres at integers) when every corner is in front of the camera
// and they fit the budget; otherwise a window of alone_region_margin_images
// image sizes around the image (the cuboid's bounds clipped to it).
AloneRegion AloneRegionFor(const Box2& corners, bool all_in_front, const Intrinsics& k,
                           const GroundTruthOptions& options) {
  const double x0 = std::floor(corners.x_min) - 1, y0 = std::floor(corners.y_min) - 1;
  const double x1 = std::ceil(corners.x_max) + 2, y1 = std::ceil(corners.y_max) + 2;
  const double budget =
      std::min<double>(static_cast<double>(options.alone_budget_images) * k.width * k.height,
                       static_cast<double>(kMaxImagePixels));
  constexpr double kCoordinateLimit = 1 << 24;  // RenderAlone's bound on region coordinates
  AloneRegion out;
  if (all_in_front && (x1 - x0) * (y1 - y0) <= budget && std::abs(x0) < kCoordinateLimit &&
      std::abs(x1) < kCoordinateLimit && std::abs(y0) < kCoordinateLimit && std::abs(y1) < kCoordinateLimit) {
    out.region =
        PixelRegion{static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1), static_cast<int>(y1)};
    out.exact = true;
    return out;
  }
  const int margin_x = options.alone_region_margin_images * k.width;
  const int margin_y = options.alone_region_margin_images * k.height;
  out.region = PixelRegion{-margin_x, -margin_y, k.width + margin_x, k.height + margin_y};
  if (all_in_front) {
    auto clampi = [](double v, int lo, int hi) {
      return static_cast<int>(std::clamp(v, double(lo), double(hi)));
    };
    out.region =
        PixelRegion{clampi(x0, -margin_x, k.width + margin_x), clampi(y0, -margin_y, k.height + margin_y),
                    clampi(x1, -margin_x, k.width + margin_x), clampi(y1, -margin_y, k.height + margin_y)};
  }
  out.exact = false;
  return out;
}

// The 2D keypoints and flags of object idx (a.keypoints_3d set): projections
// (finite behind the camera), in_image, supported, and occluded or
// self-occluded by the first hit between the camera centre and the keypoint.
// True iff every keypoint is in front of the camera.
bool AnnotateKeypoints(const SceneInstance& scene, const RenderScene& render_scene, size_t idx,
                       const Keypoints3& kps_object, const Vec3& camera_centre,
                       const GroundTruthOptions& options, ObjectAnnotation& a) {
  const Intrinsics& k = scene.intrinsics;
  const ObjectInstance& obj = scene.objects[idx];
  bool all_in_front = true;
  for (int i = 0; i < kNumKeypoints; ++i) {
    const Vec3& p = a.keypoints_3d[i];
    KeypointFlags& flags = a.keypoint_flags[i];
    const bool in_front = p.z() > 0.0;
    all_in_front = all_in_front && in_front;
    // Behind the camera the projection is meaningless: write the (finite) value
    // of the formula with |z| so that files never hold NaN; in_image is false.
    a.keypoints_2d[i] =
        in_front ? k.Project(p) : k.Project(Vec3(p.x(), p.y(), std::max(std::abs(p.z()), 1e-9)));
    flags.in_image = in_front && k.Contains(a.keypoints_2d[i]);
    flags.supported = SurfaceDistance(obj, kps_object[i]) <= options.supported_tolerance_m;
    const Vec3 p_world = obj.world_from_object * kps_object[i];
    const Vec3 d = p_world - camera_centre;
    const double dist = d.norm();
    if (dist > options.occlusion_epsilon_m) {
      const HitResult hit = render_scene.FirstHit(camera_centre, d, dist - options.occlusion_epsilon_m);
      if (hit.hit) {
        if (hit.object_index == static_cast<int>(idx)) {
          flags.self_occluded = true;
        } else {
          flags.occluded = true;
        }
      }
    }
  }
  return all_in_front;
}

// The visible and truncated fractions and the amodal box of object idx, from
// the object alone on an unbounded sensor: the pixel-centre rays over the
// bounds of its projected cuboid (the silhouette lies inside the projection of
// the cuboid's convex hull when the cuboid is in front of the camera), so
// the fractions are exact; see GroundTruthOptions for the one fallback.
void AnnotateVisibility(const RenderScene& render_scene, const RenderedFrame& frame, size_t idx,
                        const Box2& corners, bool all_in_front, const Intrinsics& k,
                        const GroundTruthOptions& options, ObjectAnnotation& a) {
  const AloneRegion alone_region = AloneRegionFor(corners, all_in_front, k, options);
  const AloneResult alone = render_scene.RenderAlone(static_cast<int>(idx), alone_region.region);
  a.visibility_exact = alone_region.exact;
  a.visible_pixels = frame.visible_pixels[idx];
  if (alone.hit_pixels > 0) {
    a.visible_fraction =
        std::min(1.0, static_cast<double>(a.visible_pixels) / static_cast<double>(alone.hit_pixels));
    a.truncation_fraction =
        1.0 - static_cast<double>(alone.hit_pixels_in_image) / static_cast<double>(alone.hit_pixels);
    a.bbox_amodal = alone.Bounds();
  } else {
    a.visible_fraction = 0.0;
    a.truncation_fraction = (a.keypoint_flags[0].in_image ? 0.0 : 1.0);
  }
}

// The annotation of object idx; `modal`: the bounds of its pixels in the id image.
ObjectAnnotation AnnotateObject(const SceneInstance& scene, const RenderScene& render_scene,
                                const RenderedFrame& frame, size_t idx, const Vec3& camera_centre,
                                const Box2& modal, const GroundTruthOptions& options) {
  const Intrinsics& k = scene.intrinsics;
  const ObjectInstance& obj = scene.objects[idx];
  ObjectAnnotation a;
  a.category = obj.category;
  a.instance_id = obj.instance_id;
  a.is_target = obj.is_target;
  a.symmetry = obj.symmetry;
  a.cam_from_object = scene.cam_from_world * obj.world_from_object;
  a.dims = obj.dims;
  a.relative_dims = RelativeDims(obj.dims);
  const Keypoints3 kps_object = CuboidKeypoints(obj.dims);
  a.keypoints_3d = TransformKeypoints(a.cam_from_object, kps_object);
  const bool all_in_front =
      AnnotateKeypoints(scene, render_scene, idx, kps_object, camera_centre, options, a);
  const Box2 corners = CornerBounds(a.keypoints_2d);
  AnnotateVisibility(render_scene, frame, idx, corners, all_in_front, k, options, a);
  a.bbox_modal = modal;
  {
    const double w1 = k.width - 1.0, h1 = k.height - 1.0;
    a.bbox_centerpose = Box2{std::clamp(corners.x_min, 0.0, w1), std::clamp(corners.y_min, 0.0, h1),
                             std::clamp(corners.x_max, 0.0, w1), std::clamp(corners.y_max, 0.0, h1)};
  }
  a.supporting_plane = TransformPlane(scene.cam_from_world, obj.supporting_plane);
  a.attributes = obj.attributes;
  return a;
}

}  // namespace

FrameAnnotation ComputeGroundTruth(const SceneInstance& scene, const RenderScene& render_scene,
                                   const RenderedFrame& frame, const GroundTruthOptions& options) {
  const Intrinsics& k = scene.intrinsics;
  CPSIM_CHECK(frame.width == k.width && frame.height == k.height, "frame size differs from the intrinsics");
  CPSIM_CHECK(frame.visible_pixels.size() == scene.objects.size(), "visible_pixels per object");
  FrameAnnotation f;
  f.scene = scene.scene_name;
  f.category = scene.category;
  f.seed = scene.seed;
  f.frame_index = scene.frame_index;
  f.sequence_index = scene.sequence_index;
  f.intrinsics = k;
  f.cam_from_world = scene.cam_from_world;
  f.ground_plane = TransformPlane(scene.cam_from_world, scene.ground_plane);
  const Rigid3 world_from_cam = scene.cam_from_world.Inverse();
  const Vec3 camera_centre = world_from_cam.translation;
  const std::vector<Box2> modal = ModalBoxes(scene, frame);
  for (size_t idx = 0; idx < scene.objects.size(); ++idx) {
    f.objects.push_back(AnnotateObject(scene, render_scene, frame, idx, camera_centre, modal[idx], options));
  }
  return f;
}

}  // namespace cpsim::sim
