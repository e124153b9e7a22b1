#include "python/convert.h"

#include <cstring>
#include <memory>
#include <utility>

#include "pipeline/core/error.h"
#include "pipeline/pose/pose_solver.h"

namespace cpsim::py_bind {

namespace {

bool IsNumber(const OrderedJson& j) { return j.is_number(); }

// A JSON list of numbers (all entries numbers): float64 if any is a float.
py::array NumberList(const OrderedJson& j) {
  bool any_float = false;
  for (const auto& v : j) any_float = any_float || v.is_number_float();
  const auto n = static_cast<py::ssize_t>(j.size());
  if (any_float) {
    py::array_t<double> a(n);
    auto m = a.mutable_unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) m(i) = j[static_cast<size_t>(i)].get<double>();
    return a;
  }
  py::array_t<long long> a(n);
  auto m = a.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < n; ++i) m(i) = j[static_cast<size_t>(i)].get<long long>();
  return a;
}

// A list of equal-length non-empty lists of numbers -> 2-D array, else none.
py::object Matrix(const OrderedJson& j) {
  const size_t cols = j[0].is_array() ? j[0].size() : 0;
  if (cols == 0) return py::none();
  bool any_float = false;
  for (const auto& row : j) {
    if (!row.is_array() || row.size() != cols) return py::none();
    for (const auto& v : row) {
      if (!IsNumber(v)) return py::none();
      any_float = any_float || v.is_number_float();
    }
  }
  const auto rows = static_cast<py::ssize_t>(j.size());
  if (any_float) {
    py::array_t<double> a({rows, static_cast<py::ssize_t>(cols)});
    auto m = a.mutable_unchecked<2>();
    for (py::ssize_t r = 0; r < rows; ++r) {
      for (size_t c = 0; c < cols; ++c) m(r, c) = j[static_cast<size_t>(r)][c].get<double>();
    }
    return a;
  }
  py::array_t<long long> a({rows, static_cast<py::ssize_t>(cols)});
  auto m = a.mutable_unchecked<2>();
  for (py::ssize_t r = 0; r < rows; ++r) {
    for (size_t c = 0; c < cols; ++c) m(r, c) = j[static_cast<size_t>(r)][c].get<long long>();
  }
  return a;
}

py::dict Dict(py::handle h, const std::string& what) {
  if (!py::isinstance<py::dict>(h)) throw py::type_error(what + ": expected a dict");
  return py::reinterpret_borrow<py::dict>(h);
}

py::object Item(const py::dict& d, const char* key, const std::string& what) {
  if (!d.contains(key)) throw py::value_error(what + ": missing key '" + key + "'");
  return d[key];
}

template <typename T>
py::array_t<T, py::array::c_style | py::array::forcecast> Cast(py::handle h, const std::string& what) {
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a) {
    PyErr_Clear();
    throw py::type_error(what + ": expected a numeric array");
  }
  return a;
}

std::string Shape(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

}  // namespace

py::object JsonToPy(const OrderedJson& j) {
  using T = OrderedJson::value_t;
  switch (j.type()) {
    case T::null:
      return py::none();
    case T::boolean:
      return py::bool_(j.get<bool>());
    case T::number_integer:
      return py::int_(j.get<long long>());
    case T::number_unsigned:
      return py::int_(j.get<unsigned long long>());
    case T::number_float:
      return py::float_(j.get<double>());
    case T::string:
      return py::str(j.get_ref<const std::string&>());
    case T::object: {
      py::dict d;
      for (const auto& [key, value] : j.items()) d[py::str(key)] = JsonToPy(value);
      return d;
    }
    case T::array: {
      if (j.empty()) return py::list();
      bool numbers = true, bools = true;
      for (const auto& v : j) {
        numbers = numbers && IsNumber(v);
        bools = bools && v.is_boolean();
      }
      if (numbers) return NumberList(j);
      if (bools) {
        py::array_t<bool> a(static_cast<py::ssize_t>(j.size()));
        auto m = a.mutable_unchecked<1>();
        for (size_t i = 0; i < j.size(); ++i) m(static_cast<py::ssize_t>(i)) = j[i].get<bool>();
        return a;
      }
      py::object matrix = Matrix(j);
      if (!matrix.is_none()) return matrix;
      py::list l;
      for (const auto& v : j) l.append(JsonToPy(v));
      return l;
    }
    default:
      break;
  }
  return py::none();
}

Json PyToJson(py::handle h, const std::string& where) {
  if (h.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(h)) return h.cast<bool>();
  if (py::isinstance<py::int_>(h)) {
    // As the JSON parser reads integers: unsigned when not negative.
    if (h.attr("__ge__")(0).cast<bool>()) {
      try {
        return h.cast<unsigned long long>();
      } catch (const py::cast_error&) {
        throw py::value_error(where + ": integer out of range");
      }
    }
    try {
      return h.cast<long long>();
    } catch (const py::cast_error&) {
      throw py::value_error(where + ": integer out of range");
    }
  }
  if (py::isinstance<py::float_>(h)) return h.cast<double>();
  if (py::isinstance<py::str>(h)) return h.cast<std::string>();
  if (py::isinstance<py::dict>(h)) {
    Json j = Json::object();
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(h)) {
      if (!py::isinstance<py::str>(k)) throw py::type_error(where + ": dict keys must be strings");
      const std::string key = k.cast<std::string>();
      j[key] = PyToJson(v, where + "." + key);
    }
    return j;
  }
  if (py::isinstance<py::array>(h)) return PyToJson(h.attr("tolist")(), where);
  if (py::isinstance<py::list>(h) || py::isinstance<py::tuple>(h)) {
    Json j = Json::array();
    size_t i = 0;
    for (const auto& v : h) j.push_back(PyToJson(v, where + "[" + std::to_string(i++) + "]"));
    return j;
  }
  // numpy scalars (np.float64 is a float already; np.int64, np.bool_ are not).
  if (py::hasattr(h, "dtype") && py::hasattr(h, "item")) return PyToJson(h.attr("item")(), where);
  throw py::type_error(where + ": cannot convert a " + std::string(py::str(h.get_type().attr("__name__"))) +
                       " to JSON");
}

py::array_t<double> ToArray(const Vec2& v) {
  py::array_t<double> a(2);
  auto m = a.mutable_unchecked<1>();
  m(0) = v.x();
  m(1) = v.y();
  return a;
}

py::array_t<double> ToArray(const Vec3& v) {
  py::array_t<double> a(3);
  auto m = a.mutable_unchecked<1>();
  for (int i = 0; i < 3; ++i) m(i) = v[i];
  return a;
}

py::array_t<double> ToArray(const Mat3& r) {
  py::array_t<double> a({3, 3});
  auto m = a.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) m(i, k) = r(i, k);
  }
  return a;
}

py::array_t<double> ToArray(const Box2& b) {
  py::array_t<double> a(4);
  auto m = a.mutable_unchecked<1>();
  m(0) = b.x_min;
  m(1) = b.y_min;
  m(2) = b.x_max;
  m(3) = b.y_max;
  return a;
}

py::array_t<double> ToArray(const std::vector<Vec2>& points) {
  py::array_t<double> a({static_cast<py::ssize_t>(points.size()), py::ssize_t{2}});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    m(static_cast<py::ssize_t>(i), 0) = points[i].x();
    m(static_cast<py::ssize_t>(i), 1) = points[i].y();
  }
  return a;
}

py::array_t<double> ToArray(const Keypoints3& points) {
  py::array_t<double> a({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    for (int k = 0; k < 3; ++k) m(static_cast<py::ssize_t>(i), k) = points[i][k];
  }
  return a;
}

std::vector<Vec2> PointsFromArray(py::handle h, const std::string& what) {
  const auto a = Cast<double>(h, what);
  if (a.ndim() != 2 || a.shape(1) != 2)
    throw py::value_error(what + ": expected shape (N, 2), got " + Shape(a));
  const auto m = a.unchecked<2>();
  std::vector<Vec2> out(static_cast<size_t>(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) out[static_cast<size_t>(i)] = Vec2(m(i, 0), m(i, 1));
  return out;
}

Keypoints3 Keypoints3FromArray(py::handle h, const std::string& what) {
  const auto a = Cast<double>(h, what);
  if (a.ndim() != 2 || a.shape(0) != kNumKeypoints || a.shape(1) != 3) {
    throw py::value_error(what + ": expected shape (9, 3) (Objectron keypoints, centre first), got " +
                          Shape(a));
  }
  const auto m = a.unchecked<2>();
  Keypoints3 k = ZeroKeypoints3();
  for (int i = 0; i < kNumKeypoints; ++i) k[static_cast<size_t>(i)] = Vec3(m(i, 0), m(i, 1), m(i, 2));
  return k;
}

Vec3 Vec3FromArray(py::handle h, const std::string& what) {
  const auto a = Cast<double>(h, what);
  if (a.ndim() != 1 || a.shape(0) != 3)
    throw py::value_error(what + ": expected shape (3,), got " + Shape(a));
  return Vec3(a.at(0), a.at(1), a.at(2));
}

Mat3 Mat3FromArray(py::handle h, const std::string& what) {
  const auto a = Cast<double>(h, what);
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) {
    throw py::value_error(what + ": expected shape (3, 3), got " + Shape(a));
  }
  Mat3 m;
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) m(i, k) = a.at(i, k);
  }
  return m;
}

py::dict AnnotationToPy(const FrameAnnotation& frame) {
  py::dict d = JsonToPy(ToJson(frame)).cast<py::dict>();
  d["K"] = ToArray(frame.intrinsics.K());
  py::list objects = d["objects"].cast<py::list>();
  for (size_t i = 0; i < frame.objects.size(); ++i) {
    py::dict o = objects[i].cast<py::dict>();
    o["R"] = ToArray(frame.objects[i].cam_from_object.RotationMatrix());
    o["t"] = ToArray(frame.objects[i].cam_from_object.translation);
  }
  return d;
}

FrameAnnotation AnnotationFromPy(py::handle h) {
  py::dict d = Dict(h, "annotation");
  py::dict copy;
  for (const auto& [k, v] : d) {
    if (py::str(k).cast<std::string>() != "K") copy[k] = v;
  }
  if (copy.contains("objects") && py::isinstance<py::list>(copy["objects"])) {
    py::list objects;
    for (const auto& o : copy["objects"].cast<py::list>()) {
      if (!py::isinstance<py::dict>(o)) {
        objects.append(o);
        continue;
      }
      py::dict oc;
      for (const auto& [k, v] : o.cast<py::dict>()) {
        const std::string key = py::str(k);
        if (key != "R" && key != "t") oc[k] = v;
      }
      objects.append(oc);
    }
    copy["objects"] = objects;
  }
  return FrameAnnotationFromJson(PyToJson(copy, "annotation"), JsonPath("annotation"));
}

py::dict PredictionToPy(const PredictedObject& p) {
  py::dict d = JsonToPy(ToJson(p)).cast<py::dict>();
  d["R"] = ToArray(p.PoseOk() ? p.cam_from_object.RotationMatrix() : Mat3::Identity());
  return d;
}

py::dict FramePredictionToPy(const FramePrediction& f) {
  py::dict d;
  d["dataset"] = f.dataset;
  d["frame_index"] = f.frame_index;
  py::list objects;
  for (const auto& o : f.objects) objects.append(PredictionToPy(o));
  d["objects"] = objects;
  return d;
}

FramePrediction FramePredictionFromPy(py::handle h) {
  py::dict d = Dict(h, "prediction");
  py::dict copy;
  for (const auto& [k, v] : d) copy[k] = v;
  if (copy.contains("objects") && py::isinstance<py::list>(copy["objects"])) {
    py::list objects;
    for (const auto& o : copy["objects"].cast<py::list>()) {
      if (!py::isinstance<py::dict>(o)) {
        objects.append(o);
        continue;
      }
      py::dict oc;
      for (const auto& [k, v] : o.cast<py::dict>()) {
        if (py::str(k).cast<std::string>() != "R") oc[k] = v;
      }
      objects.append(oc);
    }
    copy["objects"] = objects;
  }
  return FramePredictionFromJson(PyToJson(copy, "prediction"), JsonPath("prediction"));
}

py::dict HeadsToPy(Heads&& heads) {
  py::dict d;
  for (int i = 0; i < kNumHeads; ++i) {
    auto* t = new Tensor3f(std::move(heads.Get(i)));
    py::capsule owner(t, [](void* p) { delete static_cast<Tensor3f*>(p); });
    const auto c = static_cast<py::ssize_t>(t->channels()), hh = static_cast<py::ssize_t>(t->height()),
               w = static_cast<py::ssize_t>(t->width());
    const auto f = static_cast<py::ssize_t>(sizeof(float));
    d[kHeadNames[static_cast<size_t>(i)]] =
        py::array_t<float>({c, hh, w}, {hh * w * f, w * f, f}, t->data(), owner);
  }
  d["transform"] = JsonToPy(heads.transform.ToJson());
  const cv::Mat m = heads.transform.ImageToInputMatrix();
  py::array_t<double> a({2, 3});
  auto am = a.mutable_unchecked<2>();
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 3; ++c) am(r, c) = m.at<double>(r, c);
  }
  d["image_to_input"] = a;
  return d;
}

Heads HeadsFromPy(py::handle h) {
  py::dict d = Dict(h, "heads");
  for (const auto& [k, v] : d) {
    const std::string key = py::str(k);
    bool known = key == "transform" || key == "image_to_input";
    for (const char* name : kHeadNames) known = known || key == name;
    if (!known) {
      throw py::value_error("heads: unknown key '" + key +
                            "' (expected hm, wh, hps, reg, hm_hp, hp_offset, scale, transform)");
    }
  }
  Heads heads;
  heads.transform = LetterboxTransform::FromJson(PyToJson(Item(d, "transform", "heads"), "heads.transform"),
                                                 JsonPath("heads", "transform"));
  for (int i = 0; i < kNumHeads; ++i) {
    const std::string name = kHeadNames[static_cast<size_t>(i)];
    const auto a = Cast<float>(Item(d, name.c_str(), "heads"), "heads['" + name + "']");
    if (a.ndim() != 3)
      throw py::value_error("heads['" + name + "']: expected shape (C, H, W), got " + Shape(a));
    Tensor3f t(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), static_cast<int>(a.shape(2)));
    if (t.size() > 0) std::memcpy(t.data(), a.data(), t.size() * sizeof(float));
    heads.Get(i) = std::move(t);
  }
  heads.Check("heads");
  return heads;
}

py::dict DetectionToPy(const Detection& d) {
  py::dict o;
  o["rank"] = d.rank;
  o["class_id"] = d.class_id;
  o["cell"] = py::make_tuple(d.cell_x, d.cell_y);
  o["peak_score"] = d.peak_score;
  o["score"] = d.score;
  o["ct"] = ToArray(d.ct);
  o["bbox"] = ToArray(d.bbox);
  o["kps"] = ToArray(d.kps);
  o["kps_displacement_mean"] = ToArray(d.kps_displacement_mean);
  o["kps_heatmap_mean"] = ToArray(d.kps_heatmap_mean);
  o["kps_heatmap"] = ToArray(d.kps_heatmap);
  py::array_t<double> s(kNumVertices);
  for (int j = 0; j < kNumVertices; ++j) s.mutable_at(j) = d.kps_heatmap_score[static_cast<size_t>(j)];
  o["kps_heatmap_score"] = s;
  o["obj_scale"] = ToArray(d.obj_scale);
  o["points"] = ToArray(d.points);
  py::array_t<int> v(static_cast<py::ssize_t>(d.point_vertex.size()));
  for (size_t i = 0; i < d.point_vertex.size(); ++i)
    v.mutable_at(static_cast<py::ssize_t>(i)) = d.point_vertex[i];
  o["point_vertex"] = v;
  py::dict g;
  g["ct"] = ToArray(d.grid.ct);
  g["bbox"] = ToArray(d.grid.bbox);
  g["kps"] = ToArray(d.grid.kps);
  g["kps_displacement_mean"] = ToArray(d.grid.kps_displacement_mean);
  g["kps_heatmap_mean"] = ToArray(d.grid.kps_heatmap_mean);
  g["kps_heatmap"] = ToArray(d.grid.kps_heatmap);
  g["points"] = ToArray(d.grid.points);
  o["grid"] = g;
  return o;
}

Detection DetectionFromPy(py::handle h) {
  py::dict o = Dict(h, "detection");
  Detection d;
  d.points = PointsFromArray(Item(o, "points", "detection"), "detection['points']");
  const auto v = Cast<int>(Item(o, "point_vertex", "detection"), "detection['point_vertex']");
  if (v.ndim() != 1 || static_cast<size_t>(v.shape(0)) != d.points.size()) {
    throw py::value_error("detection['point_vertex']: expected one vertex index per point, shape (" +
                          std::to_string(d.points.size()) + ",), got " + Shape(v));
  }
  for (py::ssize_t i = 0; i < v.shape(0); ++i) d.point_vertex.push_back(v.at(i));
  d.obj_scale = Vec3FromArray(Item(o, "obj_scale", "detection"), "detection['obj_scale']");
  const auto read8 = [&](const char* key, std::array<Vec2, kNumVertices>* out) {
    const std::vector<Vec2> p = PointsFromArray(o[key], std::string("detection['") + key + "']");
    if (p.size() != kNumVertices)
      throw py::value_error(std::string("detection['") + key + "']: expected 8 points");
    for (int j = 0; j < kNumVertices; ++j) (*out)[static_cast<size_t>(j)] = p[static_cast<size_t>(j)];
  };
  read8("kps_displacement_mean", &d.kps_displacement_mean);
  if (o.contains("kps_heatmap_mean")) read8("kps_heatmap_mean", &d.kps_heatmap_mean);
  if (o.contains("score")) d.score = o["score"].cast<double>();
  if (o.contains("ct")) {
    const std::vector<Vec2> c = PointsFromArray(py::array(o["ct"]).attr("reshape")(1, 2), "detection['ct']");
    d.ct = c[0];
  }
  if (o.contains("bbox")) {
    const auto b = Cast<double>(o["bbox"], "detection['bbox']");
    if (b.ndim() != 1 || b.shape(0) != 4) throw py::value_error("detection['bbox']: expected shape (4,)");
    d.bbox = Box2{b.at(0), b.at(1), b.at(2), b.at(3)};
  }
  return d;
}

namespace {

template <typename T>
T Get(py::handle v, const std::string& function, const std::string& key) {
  try {
    return v.cast<T>();
  } catch (const py::cast_error&) {
    throw py::type_error(function + ": option '" + key + "' has the wrong type");
  }
}

// Sets the decode option `key` from v; false if `key` is none.
bool SetDecodeOption(const std::string& key, py::handle v, const std::string& function, DecodeOptions* o) {
  DecodeOptions& d = *o;
  const auto num = [&]() { return Get<double>(v, function, key); };
  const auto integer = [&]() { return Get<int>(v, function, key); };
  const auto flag = [&]() { return Get<bool>(v, function, key); };
  const auto text = [&]() { return Get<std::string>(v, function, key); };
  if (key == "strategy")
    d.strategy = ParseStrategy(text(), function);
  else if (key == "k" || key == "top_k")
    d.top_k = integer();
  else if (key == "vertex_top_k")
    d.vertex_top_k = integer();
  else if (key == "vertex_threshold")
    d.vertex_threshold = num();
  else if (key == "keep_threshold")
    d.keep_threshold = num();
  else if (key == "distance_fraction")
    d.distance_fraction = num();
  else if (key == "mean_distance_fraction")
    d.mean_distance_fraction = num();
  else if (key == "mean_center_threshold")
    d.mean_center_threshold = num();
  else if (key == "mean_box") {
    const std::string rule = text();
    if (rule == "reference")
      d.mean_box_rule = MeanBoxRule::kReferenceAbsolute;
    else if (rule == "relative")
      d.mean_box_rule = MeanBoxRule::kRelative;
    else
      throw InputError(function, "mean_box", "reference or relative, got '" + rule + "'");
  } else if (key == "mean_box_low")
    d.mean_box_low = num();
  else if (key == "mean_box_high")
    d.mean_box_high = num();
  else if (key == "relative_box_margin")
    d.relative_box_margin = num();
  else if (key == "torch_bool_bug")
    d.emulate_torch_bool_mask_bug = flag();
  else if (key == "soft_nms")
    d.soft_nms = flag();
  else if (key == "soft_nms_sigma")
    d.soft_nms_sigma = num();
  else if (key == "soft_nms_threshold")
    d.soft_nms_threshold = num();
  else if (key == "seed")
    d.sampling_seed = Get<unsigned long long>(v, function, key);
  else if (key == "samples_per_vertex")
    d.samples_per_vertex = integer();
  else if (key == "sampling_heatmap_weight")
    d.sampling_heatmap_weight = num();
  else if (key == "sampling_displacement_sigma")
    d.sampling_displacement_sigma = num();
  else if (key == "sampling_min_sigma")
    d.sampling_min_sigma = num();
  else if (key == "sampling_max_sigma")
    d.sampling_max_sigma = num();
  else
    return false;
  return true;
}

// Sets the pose option `key` from v; false if `key` is none.
bool SetPoseOption(const std::string& key, py::handle v, const std::string& function,
                   FrameInferOptions* opts) {
  FrameInferOptions& o = *opts;
  const auto flag = [&]() { return Get<bool>(v, function, key); };
  const auto text = [&]() { return Get<std::string>(v, function, key); };
  if (key == "dims")
    o.pose.dims_source = ParseDimsSource(text(), function, "dims");
  else if (key == "post_checks")
    o.pose.pnp.reference_post_checks = flag();
  else
    return false;
  return true;
}

// Sets the scale option `key` from v; false if `key` is none.
bool SetScaleOption(const std::string& key, py::handle v, const std::string& function,
                    FrameInferOptions* opts) {
  FrameInferOptions& o = *opts;
  const auto num = [&]() { return Get<double>(v, function, key); };
  const auto integer = [&]() { return Get<int>(v, function, key); };
  const auto text = [&]() { return Get<std::string>(v, function, key); };
  if (key == "scale")
    o.scale = ParseScaleMethod(text(), function + " scale");
  else if (key == "height")
    o.known_height_m = num();
  else if (key == "gt_scale") {
    const std::string mode = text();
    if (mode == "gt_height")
      o.gt_scale = GtScaleMode::kHeight;
    else if (mode == "gt_centre_depth")
      o.gt_scale = GtScaleMode::kCentreDepth;
    else
      throw InputError(function, "gt_scale", "gt_height or gt_centre_depth, got '" + mode + "'");
  } else if (key == "plane_min_ray_plane_cosine")
    o.plane.min_ray_plane_cosine = num();
  else if (key == "depth_quantile")
    o.depth.quantile = num();
  else if (key == "depth_min_valid_pixels")
    o.depth.min_valid_pixels = integer();
  else if (key == "depth_stride")
    o.depth.stride = integer();
  else if (key == "depth_inlier_band")
    o.depth.inlier_band = num();
  else if (key == "depth_min_inlier_fraction")
    o.depth.min_inlier_fraction = num();
  else
    return false;
  return true;
}

}  // namespace

FrameInferOptions InferOptionsFromKwargs(const py::kwargs& kwargs, unsigned groups,
                                         const std::string& function) {
  FrameInferOptions o;
  for (const auto& [k, v] : kwargs) {
    const std::string key = py::str(k);
    bool used = (groups & kDecodeOptions) && SetDecodeOption(key, v, function, &o.decode);
    if (!used && (groups & kPoseOptions)) used = SetPoseOption(key, v, function, &o);
    if (!used && (groups & kScaleOptions)) used = SetScaleOption(key, v, function, &o);
    if (!used)
      throw py::type_error(function + "() got an unexpected keyword argument '" + key + "' (docs/python.md)");
  }
  return o;
}

}  // namespace cpsim::py_bind
