#include "pipeline/core/prediction.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/json_lines.h"

namespace fs = std::filesystem;

namespace cpsim {

std::string PoseStatusName(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk:
      return "ok";
    case PoseStatus::kTooFewPoints:
      return "too_few_points";
    case PoseStatus::kSolverFailed:
      return "solver_failed";
    case PoseStatus::kBehindCamera:
      return "behind_camera";
    case PoseStatus::kPostCheck:
      return "post_check";
    case PoseStatus::kNotRun:
      return "not_run";
  }
  return "not_run";
}

PoseStatus ParsePoseStatus(const std::string& name, const JsonPath& at) {
  for (PoseStatus s : {PoseStatus::kOk, PoseStatus::kTooFewPoints, PoseStatus::kSolverFailed,
                       PoseStatus::kBehindCamera, PoseStatus::kPostCheck, PoseStatus::kNotRun}) {
    if (PoseStatusName(s) == name) return s;
  }
  at.Fail("a pose status (ok, too_few_points, solver_failed, behind_camera, post_check, not_run), got '" +
          name + "'");
}

namespace {

template <size_t N>
OrderedJson PointsToJson(const std::array<Vec2, N>& pts) {
  OrderedJson a = OrderedJson::array();
  for (const auto& p : pts) a.push_back(ToJson(p));
  return a;
}

template <size_t N>
std::array<Vec2, N> PointsFromJson(const Json& v, const JsonPath& at) {
  if (!v.is_array() || v.size() != N) at.Fail("a list of " + std::to_string(N) + " [x, y] points");
  std::array<Vec2, N> out;
  for (size_t i = 0; i < N; ++i) out[i] = GetVec2(v[i], at[i]);
  return out;
}

// Plausibility bounds of the reader (docs/formats.md, "Bounds and consistency"),
// the same as the annotation reader's: squares and products stay finite downstream.
constexpr double kMaxMetres = 1e6;   // |coordinate| of 3D points, translations, dims, obj_scale
constexpr double kMaxPixels = 1e15;  // |coordinate| of 2D points and boxes, pixels

template <typename V>
void CheckBound(const V& v, double bound, const JsonPath& at) {
  if (!(v.cwiseAbs().maxCoeff() <= bound)) {
    at.Fail("values within +-" +
            std::string(bound == kMaxPixels ? "1e15 (pixels)" : "1e6 (metres or units)"));
  }
}

template <typename Array>
void CheckBounds(const Array& pts, double bound, const JsonPath& at) {
  for (size_t i = 0; i < pts.size(); ++i) CheckBound(pts[i], bound, at[i]);
}

}  // namespace

OrderedJson ToJson(const PredictedObject& p) {
  OrderedJson j;
  j["category"] = p.category;
  j["score"] = p.score;
  j["ct"] = ToJson(p.ct);
  j["bbox"] = OrderedJson::array({p.bbox.x_min, p.bbox.y_min, p.bbox.x_max, p.bbox.y_max});
  j["kps_displacement_mean"] = PointsToJson(p.kps_displacement_mean);
  j["kps_heatmap_mean"] = PointsToJson(p.kps_heatmap_mean);
  j["obj_scale"] = ToJson(p.obj_scale);
  j["pose_status"] = PoseStatusName(p.pose_status);
  j["pnp_points"] = p.pnp_points;
  const bool ok = p.PoseOk();
  // Unset pose fields are written as zeros so the file never carries NaN.
  j["cam_from_object"] = ToJson(ok ? p.cam_from_object : Rigid3());
  j["location"] = ToJson(ok ? p.cam_from_object.translation : Vec3::Zero());
  // The same numbers as cam_from_object's (one normalisation, canonical sign w >= 0).
  j["quaternion_xyzw"] = j["cam_from_object"]["quaternion_xyzw"];
  j["dims"] = ToJson(p.dims);
  j["kps_pnp"] = ToJson(ok ? p.kps_pnp : ZeroKeypoints2());
  j["kps_3d_cam"] = ToJson(ok ? p.kps_3d_cam : ZeroKeypoints3());
  j["reprojection_error_px"] = ok ? p.reprojection_error_px : 0.0;
  j["scale_method"] = p.scale_method;
  j["scale_ok"] = p.scale_ok;
  j["scale_status"] = p.scale_status;
  j["scale_factor"] = p.scale_factor;
  return j;
}

PredictedObject PredictedObjectFromJson(const Json& j, const JsonPath& at) {
  CheckKeys(j,
            {"category",
             "score",
             "ct",
             "bbox",
             "kps_displacement_mean",
             "kps_heatmap_mean",
             "obj_scale",
             "pose_status",
             "pnp_points",
             "cam_from_object",
             "location",
             "quaternion_xyzw",
             "dims",
             "kps_pnp",
             "kps_3d_cam",
             "reprojection_error_px",
             "scale_method",
             "scale_ok",
             "scale_status",
             "scale_factor"},
            at);
  PredictedObject p;
  p.category = GetString(Member(j, "category", at), at / "category");
  p.score = GetNumber(Member(j, "score", at), at / "score", 0.0, 1.0);
  p.ct = GetVec2(Member(j, "ct", at), at / "ct");
  {
    const auto b = GetNumbers(Member(j, "bbox", at), at / "bbox", 4);
    p.bbox = Box2{b[0], b[1], b[2], b[3]};
  }
  p.kps_displacement_mean =
      PointsFromJson<kNumVertices>(Member(j, "kps_displacement_mean", at), at / "kps_displacement_mean");
  p.kps_heatmap_mean =
      PointsFromJson<kNumVertices>(Member(j, "kps_heatmap_mean", at), at / "kps_heatmap_mean");
  p.obj_scale = GetVec3(Member(j, "obj_scale", at), at / "obj_scale");
  p.pose_status =
      ParsePoseStatus(GetString(Member(j, "pose_status", at), at / "pose_status"), at / "pose_status");
  p.pnp_points = static_cast<int>(GetInt(Member(j, "pnp_points", at), at / "pnp_points", 0, 100000));
  p.cam_from_object = GetRigid3(Member(j, "cam_from_object", at), at / "cam_from_object");
  p.dims = GetVec3(Member(j, "dims", at), at / "dims");
  p.kps_pnp = GetKeypoints2(Member(j, "kps_pnp", at), at / "kps_pnp");
  p.kps_3d_cam = GetKeypoints3(Member(j, "kps_3d_cam", at), at / "kps_3d_cam");
  p.reprojection_error_px = GetNumber(Member(j, "reprojection_error_px", at), at / "reprojection_error_px");
  p.scale_method = GetString(Member(j, "scale_method", at), at / "scale_method");
  p.scale_ok = GetBool(Member(j, "scale_ok", at), at / "scale_ok");
  p.scale_status = GetString(Member(j, "scale_status", at), at / "scale_status");
  p.scale_factor = GetNumber(Member(j, "scale_factor", at), at / "scale_factor");
  // location and quaternion_xyzw duplicate cam_from_object for CenterPose users;
  // they are validated but cam_from_object is authoritative.
  GetVec3(Member(j, "location", at), at / "location");
  GetNumbers(Member(j, "quaternion_xyzw", at), at / "quaternion_xyzw", 4);
  CheckBound(p.ct, kMaxPixels, at / "ct");
  CheckBound(Vec2(std::max(std::abs(p.bbox.x_min), std::abs(p.bbox.x_max)),
                  std::max(std::abs(p.bbox.y_min), std::abs(p.bbox.y_max))),
             kMaxPixels, at / "bbox");
  CheckBounds(p.kps_displacement_mean, kMaxPixels, at / "kps_displacement_mean");
  CheckBounds(p.kps_heatmap_mean, kMaxPixels, at / "kps_heatmap_mean");
  CheckBounds(p.kps_pnp, kMaxPixels, at / "kps_pnp");
  CheckBound(p.obj_scale, kMaxMetres, at / "obj_scale");
  CheckBound(p.cam_from_object.translation, kMaxMetres, at / "cam_from_object" / "translation");
  CheckBound(p.dims, kMaxMetres, at / "dims");
  CheckBounds(p.kps_3d_cam, kMaxMetres, at / "kps_3d_cam");
  if (!(p.reprojection_error_px >= 0.0 && p.reprojection_error_px <= kMaxPixels)) {
    (at / "reprojection_error_px").Fail("a non-negative RMS error in pixels (at most 1e15)");
  }
  if (!(p.scale_factor > 0.0 && p.scale_factor <= kMaxMetres)) {
    (at / "scale_factor").Fail("a positive scale factor (metres per model unit, at most 1e6)");
  }
  if (p.PoseOk() && !(p.kps_3d_cam[0].z() > 0.0))
    (at / "kps_3d_cam").Fail("a box in front of the camera (z > 0) for pose_status ok");
  return p;
}

OrderedJson ToJson(const FramePrediction& f) {
  OrderedJson j;
  j["dataset"] = f.dataset;
  j["frame_index"] = f.frame_index;
  OrderedJson objects = OrderedJson::array();
  for (const auto& o : f.objects) objects.push_back(ToJson(o));
  j["objects"] = objects;
  return j;
}

FramePrediction FramePredictionFromJson(const Json& j, const JsonPath& at) {
  CheckKeys(j, {"dataset", "frame_index", "objects"}, at);
  FramePrediction f;
  f.dataset = GetString(Member(j, "dataset", at), at / "dataset");
  if (!IsValidNameComponent(f.dataset))
    (at / "dataset").Fail("a dataset name (one path component of [A-Za-z0-9._-])");
  f.frame_index = GetInt(Member(j, "frame_index", at), at / "frame_index", 0, 1LL << 40);
  const Json& objects = Member(j, "objects", at);
  if (!objects.is_array()) (at / "objects").Fail("a list of detections");
  for (size_t i = 0; i < objects.size(); ++i)
    f.objects.push_back(PredictedObjectFromJson(objects[i], (at / "objects")[i]));
  return f;
}

void WritePredictions(const fs::path& dir, const PredictionMeta& meta,
                      const std::vector<FramePrediction>& frames) {
  OrderedJson m;
  m["format"] = "cpsim-predictions";
  m["version"] = meta.version;
  m["info"] = meta.info;
  std::string lines;
  for (const auto& f : frames) lines += ToJson(f).dump() + "\n";
  WriteFileAtomic(dir / "predictions.jsonl", lines);
  WriteFileAtomic(dir / "meta.json", DumpJson(m));
}

PredictionMeta ReadPredictionMeta(const fs::path& dir) {
  const fs::path file = dir / "meta.json";
  if (!fs::exists(file))
    throw InputError(dir.string(), "", "a prediction folder with meta.json (made by 'cpsim infer')");
  const Json j = ReadJsonFile(file);
  const JsonPath at(file.string());
  CheckKeys(j, {"format", "version", "info"}, at);
  if (GetString(Member(j, "format", at), at / "format") != "cpsim-predictions")
    (at / "format").Fail("\"cpsim-predictions\"");
  PredictionMeta meta;
  meta.version = static_cast<int>(GetInt(Member(j, "version", at), at / "version", 1, 1000));
  if (meta.version != kPredictionVersion)
    (at / "version").Fail("prediction version " + std::to_string(kPredictionVersion));
  const Json& info = Member(j, "info", at);
  if (!info.is_object()) (at / "info").Fail("an object");
  meta.info = OrderedJson::parse(info.dump());
  return meta;
}

void ForEachJsonLine(const fs::path& file, const std::string& what,
                     const std::function<void(const Json&, const JsonPath&)>& fn) {
  CheckReadableFile(file, kMaxJsonLinesBytes, what);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", what);
  std::string line;
  long line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const Json j = ParseJsonLine(line, file.string(), line_number);
    fn(j, JsonPath(file.string() + ":" + std::to_string(line_number)));
  }
}

void ForEachPrediction(const fs::path& dir, const std::function<void(FramePrediction&&)>& fn) {
  ForEachJsonLine(dir / "predictions.jsonl", "a readable predictions.jsonl",
                  [&](const Json& j, const JsonPath& at) { fn(FramePredictionFromJson(j, at)); });
}

std::vector<FramePrediction> ReadPredictions(const fs::path& dir) {
  ReadPredictionMeta(dir);
  std::vector<FramePrediction> out;
  ForEachPrediction(dir, [&](FramePrediction&& f) { out.push_back(std::move(f)); });
  return out;
}

}  // namespace cpsim
