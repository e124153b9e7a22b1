// PoseSolver stage (data flow: Decoder -> PoseSolver(dims source) ->
// ScaleRecovery -> Prediction): chooses where the cuboid's relative dims come
// from and runs PnP (pnp.h) or keypoint lifting (lifting.h); FillPrediction
// writes the outcome into core's PredictedObject. docs/pose.md.
//
// Dims sources (CenterPose Table III):
//   predicted     the detection's scale head (x/y, 1, z/y): CenterPose's default;
//   gt            the matched ground-truth object's relative dims: the oracle row
//                 "ground-truth dims";
//   lifting       none: keypoint lifting, the "no dim. pred." row (the box's aspect
//                 ratio comes out of the solve).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/camera.h"
#include "pipeline/core/prediction.h"
#include "pipeline/core/types.h"
#include "pipeline/pose/lifting.h"
#include "pipeline/pose/pnp.h"
#include "pipeline/pose/pose_result.h"
#include "pipeline/pose/scale.h"

namespace cpsim {

enum class DimsSource { kPredicted, kGroundTruth, kLifting };
// "predicted", "gt", "lifting".
std::string DimsSourceName(DimsSource source);
// Inverse of DimsSourceName; throws InputError(source_name, key, ...) otherwise.
DimsSource ParseDimsSource(const std::string& name, const std::string& source_name = "",
                           const std::string& key = "dims");

struct PoseSolverOptions {
  // Where the relative dims come from (see above).
  DimsSource dims_source = DimsSource::kPredicted;
  // PnP settings (predicted and gt sources); pnp.reference_post_checks also
  // applies the post-checks to lifted boxes.
  PnpOptions pnp;
  // Lifting settings (lifting source).
  LiftingOptions lifting;

  // Throws InputError naming the violated field.
  void Check() const;
};

// One detection's input to the pose stage.
struct PoseInput {
  // Points for the solver and the corner vertex (0..7) each observes (the
  // strategy's list; kInvalidKeypoint entries are dropped).
  std::vector<Vec2> points_px;
  std::vector<int> vertex_indices;
  // The detection's predicted relative dims (x/y, 1, z/y) (its scale head).
  Vec3 predicted_relative_dims = Vec3::Ones();
  // The matched ground-truth object's relative dims; required for DimsSource::kGroundTruth.
  std::optional<Vec3> gt_relative_dims;
  // Objectron category name; required when the reference post-checks are on.
  std::string category;
};

// Runs the configured solver. Failures are statuses in the result (see SolvePnp,
// LiftKeypoints); throws InputError for caller errors, including kGroundTruth
// without gt_relative_dims.
PoseResult EstimatePose(const PoseInput& input, const Intrinsics& intrinsics,
                        const PoseSolverOptions& options);

// Writes a (possibly scaled) pose and its scale recovery into `object`:
// pose_status, pnp_points, cam_from_object, dims, kps_pnp (= keypoints_px, 0 =
// projection of the box centre), kps_3d_cam, reprojection_error_px (RMS),
// scale_method / scale_ok / scale_status from `scale` (nullptr = not run:
// "none", false, "not_run"), scale_factor = pose.scale_factor. A failed pose
// leaves the pose fields at their defaults and scale_ok false.
void FillPrediction(const PoseResult& pose, const ScaleResult* scale, PredictedObject* object);

}  // namespace cpsim
