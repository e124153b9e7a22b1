// Synthetic ground truth and predictions for the evaluation tests: exact boxes
// in front of an Objectron-like camera (600x800 portrait).
#pragma once

#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/camera.h"
#include "pipeline/core/cuboid.h"
#include "pipeline/core/prediction.h"
#include "pipeline/core/rigid3.h"

namespace cpsim::testing {

inline Intrinsics TestIntrinsics() { return Intrinsics::ObjectronPortrait(); }

// An upright object (object +y = camera up, i.e. -y of the OpenCV camera) at
// (x, y, z) in the camera frame, turned by `yaw` about its own up axis and seen
// from slightly above (the camera pitched down by `pitch`).
inline Rigid3 UprightPose(double x, double y, double z, double yaw = 0.0, double pitch = 0.3) {
  const Eigen::Quaterniond q = AxisAngle(Vec3::UnitX(), M_PI - pitch) * AxisAngle(Vec3::UnitY(), yaw);
  return Rigid3(q, Vec3(x, y, z));
}

inline ObjectAnnotation MakeGt(const std::string& category, int instance_id, const Rigid3& cam_from_object,
                               const Vec3& dims, double visible_fraction = 0.8,
                               const Intrinsics& intr = TestIntrinsics()) {
  ObjectAnnotation o;
  o.category = category;
  o.instance_id = instance_id;
  o.is_target = true;
  o.cam_from_object = cam_from_object;
  o.dims = dims;
  o.relative_dims = RelativeDims(dims);
  o.keypoints_3d = TransformKeypoints(cam_from_object, CuboidKeypoints(dims));
  o.keypoints_2d = ProjectKeypoints(intr, o.keypoints_3d);
  o.visible_fraction = visible_fraction;
  return o;
}

inline FrameAnnotation MakeFrame(const std::string& scene, long long frame_index,
                                 std::vector<ObjectAnnotation> objects, const std::string& category = "") {
  FrameAnnotation f;
  f.scene = scene;
  f.category = category.empty() && !objects.empty() ? objects[0].category : category;
  f.frame_index = frame_index;
  f.intrinsics = TestIntrinsics();
  f.objects = std::move(objects);
  return f;
}

// A pose-ok prediction of a metric box (scale recovered).
inline PredictedObject MakePrediction(const std::string& category, double score,
                                      const Rigid3& cam_from_object, const Vec3& dims,
                                      const Intrinsics& intr = TestIntrinsics()) {
  PredictedObject p;
  p.category = category;
  p.score = score;
  p.pose_status = PoseStatus::kOk;
  p.pnp_points = 16;
  p.cam_from_object = cam_from_object;
  p.dims = dims;
  p.obj_scale = RelativeDims(dims);
  p.kps_3d_cam = TransformKeypoints(cam_from_object, CuboidKeypoints(dims));
  p.kps_pnp = ProjectKeypoints(intr, p.kps_3d_cam);
  for (int j = 0; j < kNumVertices; ++j) {
    p.kps_displacement_mean[j] = p.kps_pnp[j + 1];
    p.kps_heatmap_mean[j] = p.kps_pnp[j + 1];
  }
  p.ct = p.kps_pnp[0];
  p.scale_method = "gt";
  p.scale_ok = true;
  p.scale_status = "ok";
  p.scale_factor = dims.y();
  return p;
}

// The prediction of a GT object, exactly.
inline PredictedObject PerfectPrediction(const ObjectAnnotation& gt, double score) {
  return MakePrediction(gt.category, score, gt.cam_from_object, gt.dims);
}

inline FramePrediction MakeFramePrediction(const FrameAnnotation& gt, std::vector<PredictedObject> objects) {
  FramePrediction p;
  p.dataset = gt.scene;
  p.frame_index = gt.frame_index;
  p.objects = std::move(objects);
  return p;
}

}  // namespace cpsim::testing

#include "pipeline/core/random.h"

namespace cpsim::testing {

// A seeded synthetic evaluation set: frames with 1-3 target objects of a few
// categories (some barely visible, some out of view), predictions with pose
// noise, pose failures, unscaled poses and false positives. Used by the merge and
// determinism tests and by bench/bench_eval.cc.
struct SyntheticEval {
  std::vector<FrameAnnotation> gt;
  std::vector<FramePrediction> pred;
};

inline SyntheticEval MakeSyntheticEval(int frames, std::uint64_t seed,
                                       const std::string& scene = "synthetic") {
  static const char* kCategories[] = {"book", "bottle", "cup", "chair", "laptop"};
  static const PoseStatus kFailures[] = {PoseStatus::kTooFewPoints, PoseStatus::kSolverFailed,
                                         PoseStatus::kBehindCamera, PoseStatus::kPostCheck};
  SyntheticEval s;
  for (int f = 0; f < frames; ++f) {
    Rng rng(SeedFor(seed, "synthetic-eval", {static_cast<std::uint64_t>(f)}));
    std::vector<ObjectAnnotation> objects;
    const int n = 1 + static_cast<int>(rng.UniformInt(3));
    for (int i = 0; i < n; ++i) {
      const char* cat = kCategories[rng.UniformInt(5)];
      const Vec3 dims(rng.Uniform(0.1, 0.5), rng.Uniform(0.1, 0.6), rng.Uniform(0.1, 0.5));
      const double x = rng.Bernoulli(0.05) ? 3.0 : rng.Uniform(-0.4, 0.4);  // a few out of view
      const Rigid3 pose = UprightPose(x, rng.Uniform(-0.3, 0.3), rng.Uniform(1.5, 3.0),
                                      rng.Uniform(-M_PI, M_PI), rng.Uniform(0.1, 0.6));
      const double vis = rng.Bernoulli(0.2) ? rng.Uniform(0.0, 0.1) : rng.Uniform(0.2, 1.0);
      objects.push_back(MakeGt(cat, i + 1, pose, dims, vis));
    }
    FrameAnnotation gt = MakeFrame(scene, f, objects, objects[0].category);
    std::vector<PredictedObject> preds;
    for (const auto& o : gt.objects) {
      if (rng.Bernoulli(0.1)) continue;  // missed
      const Rigid3 noisy(o.cam_from_object.rotation * AxisAngle(Vec3::UnitY(), rng.Normal(0.0, 0.15)) *
                             AxisAngle(Vec3::UnitX(), rng.Normal(0.0, 0.05)),
                         o.cam_from_object.translation +
                             Vec3(rng.Normal(0, 0.03), rng.Normal(0, 0.03), rng.Normal(0, 0.08)));
      const Vec3 dims =
          o.dims.cwiseProduct(Vec3(1 + rng.Normal(0, 0.05), 1 + rng.Normal(0, 0.05), 1 + rng.Normal(0, 0.05)))
              .cwiseAbs();
      PredictedObject p = MakePrediction(o.category, rng.Uniform(0.3, 1.0), noisy, dims);
      if (rng.Bernoulli(0.08)) {
        p.pose_status = kFailures[rng.UniformInt(4)];
      } else if (rng.Bernoulli(0.05)) {
        p.scale_ok = false;
        p.scale_status = "plane_missing";
      }
      preds.push_back(p);
      if (rng.Bernoulli(0.1)) {  // a duplicate detection
        const PredictedObject dup = preds.back();
        preds.push_back(dup);
      }
    }
    if (rng.Bernoulli(0.15)) {  // a false positive somewhere
      preds.push_back(
          MakePrediction(gt.objects[0].category, rng.Uniform(0.3, 1.0),
                         UprightPose(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(1, 4)),
                         Vec3(0.2, 0.2, 0.2)));
    }
    s.pred.push_back(MakeFramePrediction(gt, preds));
    s.gt.push_back(std::move(gt));
  }
  return s;
}

}  // namespace cpsim::testing

#include <filesystem>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/fs_util.h"

namespace cpsim::testing {

// Writes a synthetic set as a cpsim dataset folder (manifest.json, frames/*.json)
// and a predictions folder (meta.json, predictions.jsonl).
inline void WriteSyntheticEval(const SyntheticEval& s, const std::filesystem::path& dataset_dir,
                               const std::filesystem::path& predictions_dir) {
  DatasetManifest m;
  m.scene = s.gt.empty() ? "synthetic" : s.gt[0].scene;
  m.category = s.gt.empty() ? "book" : s.gt[0].category;
  m.frame_count = static_cast<long long>(s.gt.size());
  std::filesystem::create_directories(dataset_dir / "frames");
  WriteFileAtomic(dataset_dir / "manifest.json", DumpJson(ToJson(m)));
  for (const auto& f : s.gt) {
    WriteFrameAnnotation(dataset_dir / "frames" / (FrameStem(f.frame_index) + ".json"), f);
  }
  WritePredictions(predictions_dir, PredictionMeta(), s.pred);
}

}  // namespace cpsim::testing
