#include "pipeline/eval/eval_options.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"

namespace cpsim {

std::string ProtocolName(Protocol p) {
  switch (p) {
    case Protocol::kCenterPose:
      return "centerpose";
    case Protocol::kObjectron:
      return "objectron";
    case Protocol::kStrict:
      return "strict";
  }
  return "centerpose";
}

Protocol ParseProtocol(const std::string& name, const std::string& source, const std::string& key) {
  for (Protocol p : {Protocol::kCenterPose, Protocol::kObjectron, Protocol::kStrict}) {
    if (ProtocolName(p) == name) return p;
  }
  throw InputError(source, key, "a protocol (centerpose, objectron, strict), got '" + name + "'");
}

const char* MetricName(Metric m) {
  switch (m) {
    case kMetricIou:
      return "iou";
    case kMetricError2d:
      return "error_2d";
    case kMetricAzimuth:
      return "azimuth_error_deg";
    case kMetricElevation:
      return "elevation_error_deg";
    case kMetricRelDims:
      return "rel_dims_error";
    case kMetricScale:
      return "metric_scale_error";
    case kMetricAdd:
      return "add";
    case kMetricAddS:
      return "adds";
    case kNumMetrics:
      break;
  }
  return "?";
}

bool MetricHigherIsBetter(Metric m) { return m == kMetricIou; }

void SymmetryOptions::Check() const {
  if (!(rotations >= 1 && rotations <= 100000)) {
    throw InputError("eval options", "symmetry.rotations", "an integer in [1, 100000]");
  }
  for (const auto& c : categories) {
    if (c.empty()) throw InputError("eval options", "symmetry.categories", "non-empty category names");
  }
}

int SymmetryRotations(const ObjectAnnotation& gt, const SymmetryOptions& o) {
  if (!o.enabled) return 1;
  if (std::find(o.categories.begin(), o.categories.end(), gt.category) != o.categories.end())
    return o.rotations;
  if (o.mugs) {
    if (gt.category == "mug") return o.rotations;
    if (gt.category == "cup" && gt.attributes.is_object()) {
      const auto it = gt.attributes.find("mug");
      if (it != gt.attributes.end() && it->is_boolean() && it->get<bool>()) return o.rotations;
    }
  }
  if (o.use_annotation) {
    if (gt.symmetry.type == Symmetry::Type::kContinuousY) return o.rotations;
    if (gt.symmetry.type == Symmetry::Type::kDiscreteY) return std::max(1, gt.symmetry.order);
  }
  return 1;
}

EvalOptions EvalOptions::ForProtocol(Protocol p) {
  EvalOptions o;
  o.protocol = p;
  switch (p) {
    case Protocol::kCenterPose:
      break;
    case Protocol::kObjectron:
      o.max_error_2d = 20.0;  // its _MAX_PIXEL_ERROR (docs/reference.md, Defects item 7)
      o.symmetry.enabled = false;
      o.unmatched_confidence_zero = false;  // no ranking: confidence unused
      break;
    case Protocol::kStrict:
      o.unmatched_confidence_zero = false;
      break;
  }
  return o;
}

double EvalOptions::MaxValue(Metric m) const {
  switch (m) {
    case kMetricIou:
      return 1.0;
    case kMetricError2d:
      return max_error_2d;
    case kMetricAzimuth:
      return max_azimuth_deg;
    case kMetricElevation:
      return max_elevation_deg;
    case kMetricRelDims:
      return max_rel_dims_error;
    case kMetricScale:
      return max_metric_scale_error;
    case kMetricAdd:
      return max_add_m;
    case kMetricAddS:
      return max_adds_m;
    case kNumMetrics:
      break;
  }
  return 1.0;
}

double EvalOptions::WorstValue(Metric m) const { return m == kMetricIou ? 0.0 : MaxValue(m); }

void EvalOptions::Check() const {
  auto positive = [](double v, const char* key) {
    if (!(std::isfinite(v) && v > 0.0)) throw InputError("eval options", key, "a finite number > 0");
  };
  if (protocol != Protocol::kCenterPose && protocol != Protocol::kObjectron &&
      protocol != Protocol::kStrict) {
    throw InputError("eval options", "protocol", "centerpose, objectron or strict");
  }
  if (!(visibility_threshold >= 0.0 && visibility_threshold < 1.0)) {
    throw InputError("eval options", "visibility_threshold", "a number in [0, 1)");
  }
  positive(max_error_2d, "max_error_2d");
  positive(max_azimuth_deg, "max_azimuth_deg");
  if (max_azimuth_deg > 180.0) throw InputError("eval options", "max_azimuth_deg", "at most 180 degrees");
  positive(max_elevation_deg, "max_elevation_deg");
  if (max_elevation_deg > 180.0) throw InputError("eval options", "max_elevation_deg", "at most 180 degrees");
  positive(max_rel_dims_error, "max_rel_dims_error");
  positive(max_metric_scale_error, "max_metric_scale_error");
  positive(max_add_m, "max_add_m");
  positive(max_adds_m, "max_adds_m");
  symmetry.Check();
  iou.Check();
}

OrderedJson EvalOptions::ToJson() const {
  OrderedJson j;
  j["protocol"] = ProtocolName(protocol);
  j["visibility_threshold"] = visibility_threshold;
  j["max_error_2d"] = max_error_2d;
  j["max_azimuth_deg"] = max_azimuth_deg;
  j["max_elevation_deg"] = max_elevation_deg;
  j["max_rel_dims_error"] = max_rel_dims_error;
  j["max_metric_scale_error"] = max_metric_scale_error;
  j["max_add_m"] = max_add_m;
  j["max_adds_m"] = max_adds_m;
  j["unmatched_confidence_zero"] = unmatched_confidence_zero;
  j["require_metric_scale"] = require_metric_scale;
  j["check_frame_keys"] = check_frame_keys;
  j["symmetry"] = {{"enabled", symmetry.enabled},
                   {"categories", symmetry.categories},
                   {"mugs", symmetry.mugs},
                   {"use_annotation", symmetry.use_annotation},
                   {"rotations", symmetry.rotations}};
  j["iou"] = {{"plane_thickness", iou.plane_thickness}, {"method", IouVolumeMethodName(iou.method)}};
  return j;
}

EvalOptions EvalOptions::FromJson(const Json& j, const JsonPath& at) {
  CheckKeys(j,
            {"protocol", "visibility_threshold", "max_error_2d", "max_azimuth_deg", "max_elevation_deg",
             "max_rel_dims_error", "max_metric_scale_error", "max_add_m", "max_adds_m",
             "unmatched_confidence_zero", "require_metric_scale", "check_frame_keys", "symmetry", "iou"},
            at);
  EvalOptions o;
  {
    const std::string name = GetString(Member(j, "protocol", at), at / "protocol");
    bool found = false;
    for (Protocol p : {Protocol::kCenterPose, Protocol::kObjectron, Protocol::kStrict}) {
      if (ProtocolName(p) == name) {
        o.protocol = p;
        found = true;
      }
    }
    if (!found) (at / "protocol").Fail("centerpose, objectron or strict, got '" + name + "'");
  }
  auto num = [&](const char* key) { return GetNumber(Member(j, key, at), at / key); };
  auto flag = [&](const char* key) { return GetBool(Member(j, key, at), at / key); };
  o.visibility_threshold = num("visibility_threshold");
  o.max_error_2d = num("max_error_2d");
  o.max_azimuth_deg = num("max_azimuth_deg");
  o.max_elevation_deg = num("max_elevation_deg");
  o.max_rel_dims_error = num("max_rel_dims_error");
  o.max_metric_scale_error = num("max_metric_scale_error");
  o.max_add_m = num("max_add_m");
  o.max_adds_m = num("max_adds_m");
  o.unmatched_confidence_zero = flag("unmatched_confidence_zero");
  o.require_metric_scale = flag("require_metric_scale");
  o.check_frame_keys = flag("check_frame_keys");
  {
    const Json& s = Member(j, "symmetry", at);
    const JsonPath sp = at / "symmetry";
    CheckKeys(s, {"enabled", "categories", "mugs", "use_annotation", "rotations"}, sp);
    o.symmetry.enabled = GetBool(Member(s, "enabled", sp), sp / "enabled");
    const Json& cats = Member(s, "categories", sp);
    if (!cats.is_array()) (sp / "categories").Fail("a list of category names");
    o.symmetry.categories.clear();
    for (size_t i = 0; i < cats.size(); ++i) {
      o.symmetry.categories.push_back(GetString(cats[i], (sp / "categories")[i]));
    }
    o.symmetry.mugs = GetBool(Member(s, "mugs", sp), sp / "mugs");
    o.symmetry.use_annotation = GetBool(Member(s, "use_annotation", sp), sp / "use_annotation");
    o.symmetry.rotations = static_cast<int>(GetInt(Member(s, "rotations", sp), sp / "rotations", 1, 100000));
  }
  {
    const Json& s = Member(j, "iou", at);
    const JsonPath sp = at / "iou";
    CheckKeys(s, {"plane_thickness", "method"}, sp);
    o.iou.plane_thickness = GetNumber(Member(s, "plane_thickness", sp), sp / "plane_thickness", 0.0, 1e-2);
    const std::string m = GetString(Member(s, "method", sp), sp / "method");
    if (m == "closed_form") {
      o.iou.method = IouVolumeMethod::kClosedForm;
    } else if (m == "qhull") {
      o.iou.method = IouVolumeMethod::kQhull;
    } else {
      (sp / "method").Fail("closed_form or qhull, got '" + m + "'");
    }
  }
  try {
    o.Check();
  } catch (const InputError& e) {
    at.Fail("valid evaluation options (" + e.expectation() + " for " + e.location() + ")");
  }
  return o;
}

ThresholdArray LinspaceThresholds(double max) {
  ThresholdArray t;
  const double step = max / static_cast<double>(kNumThresholds - 1);
  for (int i = 0; i < kNumThresholds; ++i) t[i] = static_cast<double>(i) * step;
  t[kNumThresholds - 1] = max;
  return t;
}

}  // namespace cpsim
