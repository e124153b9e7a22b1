// Scale recovery (docs/reference.md#scale): a monocular pose of a box with known RELATIVE dims is
// known up to one factor s > 0. Scaling about the camera centre (translation,
// 3D keypoints and dims all times s, rotation unchanged) keeps every 2D projection
// (s X projects like X), so the images cannot tell s; each method below fixes it
// from one extra piece of information. Every method returns a ScaleResult and
// reports failure (a status other than kOk, factor = 1, a message naming the reason) instead of
// a wrong number; ApplyScale then applies the factor. docs/pose.md, "Scale".
//
// Frames and units: OpenCV camera frame; metres for everything measured (heights,
// planes, depth); the factor converts the pose's current units (unit-height model
// units before any scaling) into metres.
#pragma once

#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/camera.h"
#include "pipeline/core/types.h"
#include "pipeline/pose/pose_result.h"

namespace cpsim {

// Which scale recovery the pipeline runs on each pose (the methods below):
//   kPlane        ScaleFromGroundPlane with the frame's ground plane (Objectron);
//   kHeight       ScaleFromHeight with a known object height;
//   kDepth        ScaleFromDepth with the frame's depth image;
//   kGroundTruth  ScaleFromGroundTruth with the ground-truth object (oracle ablation);
//   kNone         no recovery: the pose stays in unit-height model units.
enum class ScaleMethod { kPlane, kHeight, kDepth, kGroundTruth, kNone };
// "plane", "height", "depth", "gt", "none".
std::string ScaleMethodName(ScaleMethod m);
// Inverse of ScaleMethodName; throws InputError(source, "", ...) for anything else.
ScaleMethod ParseScaleMethod(const std::string& name, const std::string& source = "--scale");

// The largest scale factor a recovery may return (metres per model unit): the
// prediction format's bound on scale_factor.
inline constexpr double kMaxScaleFactor = 1e6;

// Why a scale recovery failed (or that it succeeded); `message` says it in one line.
enum class ScaleStatus {
  kOk,
  kNotRun,        // no recovery ran (the default)
  kPoseNotOk,     // the pose given is not ok (or not finite, or with a non-positive height)
  kInvalidInput,  // the known height, the ground-truth value or the plane is not finite and positive
  kDegenerate,    // the camera lies in the plane, a ray is parallel to it, or the plane is behind the camera
  kNoDepth,       // no depth image, or one of another size than the camera's
  kNoSupport,     // the box covers no pixel, or too few valid depth pixels lie on it
  kDepthDisagrees,  // too few of the depth pixels agree with the model
  kNoTarget,        // no ground-truth target to take the oracle scale from (pipeline/infer)
  kOutOfRange,      // the factor, or the scaled pose, is beyond what a prediction can hold
};
// "ok", "not_run", "pose_not_ok", "invalid_input", "degenerate", "no_depth",
// "no_support", "depth_disagrees", "no_target", "out_of_range".
std::string ScaleStatusName(ScaleStatus s);

struct ScaleResult {
  ScaleStatus status = ScaleStatus::kNotRun;
  // "ok" or why not (one line): the text the predictions file keeps as
  // scale_status (docs/formats.md).
  std::string message = "not_run";
  // Multiply the pose by this (metres per current unit); 1 on failure.
  double factor = 1.0;
  // "height", "plane", "depth", "gt_height", "gt_centre_depth".
  std::string method;
  // Depth method: pixels whose ray meets the model box / of those, pixels with a
  // valid depth / of those, pixels whose ratio lies within inlier_band of the factor.
  long long support_pixels = 0;
  long long valid_pixels = 0;
  long long inlier_pixels = 0;
  // Plane method: the 4 per-corner factors (p.n)/(v_k.n) (before averaging), and
  // max/min of them (1 for a box resting exactly on the plane).
  std::vector<double> corner_factors;
  double corner_factor_spread = 1.0;

  bool ok() const { return status == ScaleStatus::kOk; }
  // One line: status, method, factor, message.
  std::string ToString() const;
};

// Scale from a known metric object height (the paper's robot experiment; NVIDIA's
// cuboid_scaling_factor): factor = height_m / pose.dims.y(). Fails if the pose is
// not ok or height_m is not positive and finite.
ScaleResult ScaleFromHeight(const PoseResult& pose, double height_m);

struct PlaneScaleOptions {
  // Fail as "parallel" if, for one of the 4 chosen corners, |v_k . n| < this times
  // |v_k| (the ray to the corner grazes the plane: the factor blows up).
  double min_ray_plane_cosine = 1e-6;

  // Throws InputError("PlaneScaleOptions", "<field>", ...) naming the violated field.
  void Check() const;
};

// Scale from the supporting plane (Objectron's evaluation; docs/reference.md#scale): with plane
// point p and unit normal n in the camera frame, and v_k the pose's 8 corners in
// the camera frame (current units), take the 4 corners with the smallest v_k . n
// (the bottom face when n points up) and average s_k = (p . n) / (v_k . n)
// (so that s v_k lies on the plane).
// Sign convention: the camera must be on the side of the plane the object rests
// on, so n is first oriented to point from the plane towards the camera
// (n . (0 - p) > 0; flipped if not). Either orientation of the input normal then
// gives the same factor; a normal pointing down would otherwise select the top face.
// Fails if: the pose is not ok; p or n is non-finite or n is zero; the camera lies
// in the plane (its distance |p . n| / |n| to the plane is below 1e-12 m); a chosen corner's
// ray is parallel to the plane (see options); the plane is behind the camera (the
// rays to the bottom corners never reach it: v_k . n >= 0, i.e. s_k <= 0); or the
// mean factor is non-positive or non-finite.
ScaleResult ScaleFromGroundPlane(const PoseResult& pose, const Plane& plane_cam,
                                 const PlaneScaleOptions& options = {});

// A float32 depth image: metres along the optical axis (camera-frame z, not the
// ray length), row-major, width x height, pixel (col, row) centred at image
// coordinate (col, row) (pipeline/core/camera.h). Values that are not finite or
// not > 0 mean "no measurement" (EXR depth from the renderer uses +inf for
// background rays that hit nothing).
struct DepthImageView {
  int width = 0;
  int height = 0;
  const float* data = nullptr;  // width * height values, or nullptr = no depth

  float At(int col, int row) const { return data[static_cast<size_t>(row) * width + col]; }
};

struct DepthScaleOptions {
  // Quantile of the per-pixel ratios taken as the factor (0.5 = median).
  double quantile = 0.5;
  // Fail if fewer valid depth pixels than this lie on the model's silhouette.
  int min_valid_pixels = 20;
  // Sample every stride-th pixel in each direction (1 = every pixel).
  int stride = 1;
  // A ratio counts as an inlier if |ratio / factor - 1| <= inlier_band.
  double inlier_band = 0.05;
  // Fail if fewer than this fraction of the valid pixels are inliers (the depth
  // over the box mostly disagrees with the model: wrong pose or heavy occlusion).
  double min_inlier_fraction = 0.25;

  // Throws InputError("DepthScaleOptions", "<field>", ...) naming the violated field.
  void Check() const;
};

// Scale from a depth image. Estimator: for every (stride-sampled) pixel whose
// ray through the pixel centre meets the pose's model box (current units, camera
// outside the box), z_model = the depth of the box's FRONT surface along that ray
// (the entry point of the ray/box slab test); with a valid measured depth d there,
// ratio = d / z_model (the candidate pixels are those inside the bounds of the 8
// projected corners, or the whole image if a corner is behind the camera).
// factor = the `quantile` of the ratios (nth_element, deterministic). Scaling the model by s scales z_model
// by s, so an object that fills its cuboid gives ratio = s exactly; background seen through the region
// (ratios > s), occluders (ratios < s) and an object smaller than its box (ratios
// somewhat > s) are outvoted by the median while they are fewer than half of the
// valid pixels. Only the pose (no instance mask) defines the region, as at
// inference time. Fails if: the pose is not ok; no depth (data == nullptr or an
// empty image); the depth image size differs from the intrinsics' image size; the
// model box covers no pixel of the image; fewer than min_valid_pixels valid depth
// pixels on it; too few inliers; or the factor is non-positive or non-finite.
ScaleResult ScaleFromDepth(const PoseResult& pose, const Intrinsics& intrinsics, const DepthImageView& depth,
                           const DepthScaleOptions& options = {});

// Oracle scale from the ground-truth object (for ablations):
//   kHeight:      factor = gt.dims.y() / pose.dims.y() — the box gets the true
//                 metric height (= ScaleFromHeight with the true height);
//   kCentreDepth: factor = gt.cam_from_object.translation.z() /
//                 pose.cam_from_object.translation.z() — the box centre moves (along
//                 its viewing ray) to the true centre's depth.
// Fails if the pose is not ok or the GT value is not positive and finite.
enum class GtScaleMode { kHeight, kCentreDepth };
// "gt_height", "gt_centre_depth".
std::string GtScaleModeName(GtScaleMode mode);
ScaleResult ScaleFromGroundTruth(const PoseResult& pose, const ObjectAnnotation& gt,
                                 GtScaleMode mode = GtScaleMode::kHeight);

// The pose scaled about the camera centre by `factor`: translation, keypoints_cam
// and dims times factor, scale_factor times factor; rotation, pixel keypoints and
// reprojection errors unchanged. A pose that is not ok is returned unchanged.
// CPSIM_CHECK: factor positive and finite (ScaleResult::ok() guarantees it).
PoseResult ApplyScale(const PoseResult& pose, double factor);
// Applies result.factor if result.ok(), else returns the pose unchanged.
PoseResult ApplyScale(const PoseResult& pose, const ScaleResult& result);

}  // namespace cpsim
