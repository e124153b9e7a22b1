#include "pipeline/core/external_prediction.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/json_lines.h"

namespace fs = std::filesystem;

namespace cpsim {
namespace {

// The bounds of cpsim's own readers (docs/formats.md, "Bounds and consistency").
constexpr double kMaxMetres = 1e6;
constexpr double kMaxPixels = 1e15;
// keypoints_3d must lie this close (relative to the box's largest side) to the
// corners of the box fitted to them.
constexpr double kCuboidTolerance = 1e-3;

void CheckVec3Bound(const Vec3& v, const JsonPath& at) {
  if (!(v.cwiseAbs().maxCoeff() <= kMaxMetres)) at.Fail("values within +-1e6");
}

ExternalObject ObjectFromJson(const Json& j, const JsonPath& at) {
  if (!j.is_object()) at.Fail("an object");
  CheckKeys(j, {"score", "category", "pose", "dims", "keypoints_3d", "keypoints_2d"}, at);
  ExternalObject o;
  o.score = GetNumber(Member(j, "score", at), at / "score", 0.0, 1.0);
  if (HasMember(j, "category")) {
    o.category = GetString(Member(j, "category", at), at / "category");
    if (!o.category.empty())
      CheckNameComponent(o.category, at.file(), "key '" + (at / "category").path() + "'");
  }
  const bool has_pose = HasMember(j, "pose") || HasMember(j, "dims");
  const bool has_kps = HasMember(j, "keypoints_3d");
  if (has_pose == has_kps)
    at.Fail("either \"pose\" and \"dims\", or \"keypoints_3d\" (exactly one of the two)");
  if (has_pose) {
    o.box.target_from_box = GetRigid3(Member(j, "pose", at), at / "pose");
    CheckVec3Bound(o.box.target_from_box.translation, at / "pose" / "translation");
    o.box.dims = GetVec3(Member(j, "dims", at), at / "dims");
    if (!(o.box.dims.minCoeff() > 0.0 && o.box.dims.maxCoeff() <= kMaxMetres)) {
      (at / "dims").Fail("3 sides in (0, 1e6]");
    }
  } else {
    const JsonPath kat = at / "keypoints_3d";
    const Keypoints3 kps = GetKeypoints3(Member(j, "keypoints_3d", at), kat);
    for (size_t i = 0; i < kps.size(); ++i) CheckVec3Bound(kps[i], kat[i]);
    o.box = FitBox(kps);
    if (!(o.box.dims.minCoeff() > 0.0) || !o.box.target_from_box.IsFinite())
      kat.Fail("the 9 keypoints of a box");
    const Keypoints3 fitted = o.box.Keypoints();
    double worst = 0.0;
    for (int i = 0; i < kNumKeypoints; ++i) worst = std::max(worst, (fitted[i] - kps[i]).norm());
    if (!(worst <= kCuboidTolerance * o.box.dims.maxCoeff())) {
      kat.Fail("the 9 keypoints of a box, centre first, in Objectron's corner order (the fitted box is " +
               std::to_string(worst) + " away from them)");
    }
  }
  if (!(o.box.target_from_box.translation.z() > 0.0)) {
    (at / (has_pose ? "pose" : "keypoints_3d")).Fail("a box in front of the camera (centre z > 0)");
  }
  if (HasMember(j, "keypoints_2d")) {
    const JsonPath kat = at / "keypoints_2d";
    const Keypoints2 k2 = GetKeypoints2(Member(j, "keypoints_2d", at), kat);
    for (size_t i = 0; i < k2.size(); ++i) {
      if (!(k2[i].cwiseAbs().maxCoeff() <= kMaxPixels)) kat[i].Fail("values within +-1e15 (pixels)");
    }
    o.keypoints_2d = k2;
  }
  return o;
}

OrderedJson ObjectToJson(const ExternalObject& o) {
  OrderedJson j;
  j["score"] = o.score;
  if (!o.category.empty()) j["category"] = o.category;
  j["pose"] = ToJson(o.box.target_from_box);
  j["dims"] = ToJson(o.box.dims);
  if (o.keypoints_2d) j["keypoints_2d"] = ToJson(*o.keypoints_2d);
  return j;
}

}  // namespace

std::string PredictionFolderFormat(const fs::path& dir) {
  const fs::path file = dir / "meta.json";
  if (!fs::exists(file)) {
    throw InputError(dir.string(), "",
                     "a prediction folder with meta.json (made by 'cpsim infer', or in the external format "
                     "of docs/formats.md)");
  }
  const Json j = ReadJsonFile(file);
  const JsonPath at(file.string());
  if (!j.is_object()) at.Fail("an object");
  const std::string format = GetString(Member(j, "format", at), at / "format");
  if (format != "cpsim-predictions" && format != kExternalPredictionFormat) {
    (at / "format").Fail("\"cpsim-predictions\" or \"" + std::string(kExternalPredictionFormat) + "\"");
  }
  return format;
}

ExternalPredictionMeta ReadExternalPredictionMeta(const fs::path& dir) {
  const fs::path file = dir / "meta.json";
  const Json j = ReadJsonFile(file);
  const JsonPath at(file.string());
  CheckKeys(j, {"format", "version", "units", "source"}, at);
  if (GetString(Member(j, "format", at), at / "format") != kExternalPredictionFormat) {
    (at / "format").Fail("\"" + std::string(kExternalPredictionFormat) + "\"");
  }
  if (GetInt(Member(j, "version", at), at / "version", 1, 1000) != kExternalPredictionVersion) {
    (at / "version").Fail("version " + std::to_string(kExternalPredictionVersion));
  }
  ExternalPredictionMeta meta;
  const std::string units = GetString(Member(j, "units", at), at / "units");
  if (units == "metres") {
    meta.units = ExternalUnits::kMetres;
  } else if (units == "unit_height") {
    meta.units = ExternalUnits::kUnitHeight;
  } else {
    (at / "units").Fail("\"metres\" or \"unit_height\"");
  }
  if (HasMember(j, "source")) meta.source = GetString(Member(j, "source", at), at / "source");
  return meta;
}

ExternalFrame ExternalFrameFromJson(const Json& j, const JsonPath& at) {
  if (!j.is_object()) at.Fail("an object");
  CheckKeys(j, {"dataset", "frame_index", "objects"}, at);
  ExternalFrame f;
  f.dataset = GetString(Member(j, "dataset", at), at / "dataset");
  CheckNameComponent(f.dataset, at.file(), "key '" + (at / "dataset").path() + "'");
  f.frame_index = GetInt(Member(j, "frame_index", at), at / "frame_index", 0, 1000000000000LL);
  const Json& objects = Member(j, "objects", at);
  if (!objects.is_array()) (at / "objects").Fail("a list (empty where nothing was detected)");
  for (size_t i = 0; i < objects.size(); ++i)
    f.objects.push_back(ObjectFromJson(objects[i], (at / "objects")[i]));
  return f;
}

void ForEachExternalPrediction(const fs::path& dir, const std::function<void(ExternalFrame&&)>& fn) {
  ForEachJsonLine(dir / "predictions.jsonl", "a readable predictions.jsonl",
                  [&](const Json& j, const JsonPath& at) { fn(ExternalFrameFromJson(j, at)); });
}

PredictedObject ToPredictedObject(const ExternalObject& o, ExternalUnits units,
                                  const Intrinsics& intrinsics) {
  PredictedObject p;
  p.category = o.category;
  p.score = o.score;
  p.pose_status = PoseStatus::kOk;
  p.cam_from_object = o.box.target_from_box;
  p.dims = o.box.dims;
  p.kps_3d_cam = o.box.Keypoints();
  p.kps_pnp = o.keypoints_2d ? *o.keypoints_2d : ProjectKeypoints(intrinsics, p.kps_3d_cam);
  p.ct = p.kps_pnp[0];
  p.bbox = Box2{p.kps_pnp[1].x(), p.kps_pnp[1].y(), p.kps_pnp[1].x(), p.kps_pnp[1].y()};
  for (int j = 0; j < kNumVertices; ++j) {
    const Vec2& v = p.kps_pnp[static_cast<size_t>(j) + 1];
    p.kps_displacement_mean[static_cast<size_t>(j)] = v;
    p.kps_heatmap_mean[static_cast<size_t>(j)] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
    p.bbox.x_min = std::min(p.bbox.x_min, v.x());
    p.bbox.y_min = std::min(p.bbox.y_min, v.y());
    p.bbox.x_max = std::max(p.bbox.x_max, v.x());
    p.bbox.y_max = std::max(p.bbox.y_max, v.y());
  }
  p.obj_scale = RelativeDims(o.box.dims);
  p.pnp_points = 0;
  p.reprojection_error_px = 0.0;
  p.scale_method = "external";
  p.scale_ok = units == ExternalUnits::kMetres;
  p.scale_status = p.scale_ok ? "ok" : "not_run";
  p.scale_factor = o.box.dims.y();
  return p;
}

FramePrediction ToFramePrediction(const ExternalFrame& f, ExternalUnits units, const Intrinsics& intrinsics) {
  FramePrediction out;
  out.dataset = f.dataset;
  out.frame_index = f.frame_index;
  for (const ExternalObject& o : f.objects) out.objects.push_back(ToPredictedObject(o, units, intrinsics));
  return out;
}

void WriteExternalPredictions(const fs::path& dir, const ExternalPredictionMeta& meta,
                              const std::vector<ExternalFrame>& frames) {
  OrderedJson m;
  m["format"] = kExternalPredictionFormat;
  m["version"] = kExternalPredictionVersion;
  m["units"] = meta.units == ExternalUnits::kMetres ? "metres" : "unit_height";
  if (!meta.source.empty()) m["source"] = meta.source;
  std::string lines;
  for (const ExternalFrame& f : frames) {
    OrderedJson j;
    j["dataset"] = f.dataset;
    j["frame_index"] = f.frame_index;
    j["objects"] = OrderedJson::array();
    for (const ExternalObject& o : f.objects) j["objects"].push_back(ObjectToJson(o));
    lines += j.dump() + "\n";
  }
  WriteFileAtomic(dir / "predictions.jsonl", lines);
  WriteFileAtomic(dir / "meta.json", DumpJson(m));
}

}  // namespace cpsim
