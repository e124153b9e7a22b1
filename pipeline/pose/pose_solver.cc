#include "pipeline/pose/pose_solver.h"

#include "pipeline/core/error.h"

namespace cpsim {

std::string DimsSourceName(DimsSource source) {
  switch (source) {
    case DimsSource::kPredicted:
      return "predicted";
    case DimsSource::kGroundTruth:
      return "gt";
    case DimsSource::kLifting:
      return "lifting";
  }
  return "predicted";
}

DimsSource ParseDimsSource(const std::string& name, const std::string& source_name, const std::string& key) {
  for (DimsSource s : {DimsSource::kPredicted, DimsSource::kGroundTruth, DimsSource::kLifting}) {
    if (DimsSourceName(s) == name) return s;
  }
  throw InputError(source_name, "key '" + key + "'",
                   "a dims source (predicted, gt, lifting), got '" + name + "'");
}

void PoseSolverOptions::Check() const {
  pnp.Check();
  lifting.Check();
}

PoseResult EstimatePose(const PoseInput& input, const Intrinsics& intrinsics,
                        const PoseSolverOptions& options) {
  options.Check();
  if (options.dims_source == DimsSource::kLifting) {
    if (options.pnp.reference_post_checks && input.category.empty()) {
      throw InputError("EstimatePose", "key 'category'", "a category name when reference_post_checks is set");
    }
    PoseResult pose = LiftKeypoints(input.points_px, input.vertex_indices, intrinsics, options.lifting).pose;
    if (pose.ok() && options.pnp.reference_post_checks) {
      const PostCheckResult check = ReferencePostCheck(pose, intrinsics, input.category);
      if (!check.ok())
        return PoseFailure(PoseStatus::kPostCheck, check.message, pose.method, pose.num_points);
    }
    return pose;
  }
  Vec3 dims = input.predicted_relative_dims;
  if (options.dims_source == DimsSource::kGroundTruth) {
    if (!input.gt_relative_dims.has_value()) {
      throw InputError("EstimatePose", "key 'gt_relative_dims'",
                       "ground-truth relative dims for dims source 'gt'");
    }
    dims = *input.gt_relative_dims;
  }
  return SolvePnp(input.points_px, input.vertex_indices, dims, intrinsics, options.pnp, input.category);
}

void FillPrediction(const PoseResult& pose, const ScaleResult* scale, PredictedObject* object) {
  CPSIM_CHECK(object != nullptr, "FillPrediction: null object");
  object->pose_status = pose.status;
  object->pnp_points = pose.num_points;
  object->cam_from_object = pose.cam_from_object;
  object->dims = pose.dims;
  object->kps_pnp = pose.keypoints_px;
  object->kps_3d_cam = pose.keypoints_cam;
  object->reprojection_error_px = pose.rms_reprojection_error_px;
  object->scale_factor = pose.scale_factor;
  if (scale == nullptr) {
    object->scale_method = "none";
    object->scale_ok = false;
    object->scale_status = "not_run";
  } else {
    object->scale_method = scale->method;
    object->scale_ok = scale->ok() && pose.ok();
    object->scale_status = scale->message;
  }
}

}  // namespace cpsim
