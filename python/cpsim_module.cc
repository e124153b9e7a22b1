// The `cpsim` Python module (docs/python.md): the pipeline libraries with numpy
// in and out. Datasets and images, the oracle training targets, decoding, pose
// and scale, the per-frame pipeline, 3D IoU and the evaluation report. Every
// function runs the same C++ code as the `cpsim` command.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pipeline/core/dataset_index.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_io.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/core/image_io.h"
#include "pipeline/core/version.h"
#include "pipeline/eval/evaluate_stored.h"
#include "pipeline/eval/evaluator.h"
#include "pipeline/eval/iou3d.h"
#include "pipeline/eval/report_io.h"
#include "pipeline/heads/head_source.h"
#include "pipeline/infer/frame_infer.h"
#include "python/convert.h"

namespace cpsim::py_bind {
namespace {

namespace fs = std::filesystem;

// ---- Datasets and images ----

py::array RgbImage(const DatasetIndex& ds, long long frame_index) {
  cv::Mat rgb;
  {
    py::gil_scoped_release release;
    // The one checked reader of frame images (pipeline/core/image_io.h), as `cpsim infer` reads them.
    const cv::Mat bgr = ReadFrameRgb(ds.root, ds.ReadFrame(frame_index));
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  }
  py::array_t<std::uint8_t> out(
      {static_cast<py::ssize_t>(rgb.rows), static_cast<py::ssize_t>(rgb.cols), py::ssize_t{3}});
  for (int r = 0; r < rgb.rows; ++r) {
    std::memcpy(out.mutable_data(r), rgb.ptr<std::uint8_t>(r), static_cast<size_t>(rgb.cols) * 3);
  }
  return out;
}

py::array DepthImage(const DatasetIndex& ds, long long frame_index) {
  int w = 0, h = 0;
  std::vector<float> z;
  {
    py::gil_scoped_release release;
    const FrameAnnotation a = ds.ReadFrame(frame_index);
    // The checked frame reader (named by the annotation, recorded CRC-32, the
    // annotation's size), as `cpsim infer` reads depth.
    ExrImage image = ReadFrameExr(ds.root, a, "depth");
    w = image.width;
    h = image.height;
    z = TakeFloatChannel(image, "Z", (ds.root / "frames" / a.depth_file).string());
  }
  py::array_t<float> out({static_cast<py::ssize_t>(h), static_cast<py::ssize_t>(w)});
  std::copy(z.begin(), z.end(), out.mutable_data());
  return out;
}

// A frame's EXR image (instance ids, normals), read without the GIL.
ExrImage FrameExr(const DatasetIndex& ds, long long frame_index, bool normals, fs::path* file) {
  py::gil_scoped_release release;
  const FrameAnnotation a = ds.ReadFrame(frame_index);
  const std::string key = normals ? "normals" : "instance";
  ExrImage image = ReadFrameExr(ds.root, a, key);  // refuses a frame that names no such file
  *file = ds.root / "frames" / ImageFileName(a, key);
  return image;
}

py::array InstanceImage(const DatasetIndex& ds, long long frame_index) {
  fs::path file;
  const ExrImage image = FrameExr(ds, frame_index, false, &file);
  const ExrChannel* c = image.Find("id");
  if (c == nullptr || c->type != ExrChannel::Type::kUint)
    throw InputError(file.string(), "channel 'id'", "a uint32 channel");
  py::array_t<std::uint32_t> out(
      {static_cast<py::ssize_t>(image.height), static_cast<py::ssize_t>(image.width)});
  std::copy(c->u.begin(), c->u.end(), out.mutable_data());
  return out;
}

py::array NormalsImage(const DatasetIndex& ds, long long frame_index) {
  fs::path file;
  const ExrImage image = FrameExr(ds, frame_index, true, &file);
  py::array_t<float> out(
      {static_cast<py::ssize_t>(image.height), static_cast<py::ssize_t>(image.width), py::ssize_t{3}});
  float* o = out.mutable_data();
  const size_t n = static_cast<size_t>(image.width) * static_cast<size_t>(image.height);
  for (int k = 0; k < 3; ++k) {
    const std::string name = std::string("N.") + "XYZ"[k];
    const ExrChannel* c = image.Find(name);
    if (c == nullptr || c->type != ExrChannel::Type::kFloat)
      throw InputError(file.string(), "channel '" + name + "'", "a float channel");
    for (size_t i = 0; i < n; ++i) o[i * 3 + static_cast<size_t>(k)] = c->f[i];
  }
  return out;
}

// ---- Pipeline ----

HeadSourceOptions HeadOptions(const py::object& input_size, const std::string& resize,
                              bool reference_truncation, double min_overlap, int fill_radius,
                              int num_classes) {
  HeadSourceOptions o;
  if (py::isinstance<py::int_>(input_size)) {
    o.input_width = o.input_height = input_size.cast<int>();
  } else {
    const auto wh = input_size.cast<std::pair<int, int>>();
    o.input_width = wh.first;
    o.input_height = wh.second;
  }
  o.resize = ParseResizeMode(resize, "encode_targets", "resize");
  o.oracle.reference_truncation = reference_truncation;
  o.oracle.min_overlap = min_overlap;
  o.oracle.fill_radius = fill_radius;
  o.oracle.num_classes = num_classes;
  o.Check();
  return o;
}

py::dict EncodeTargets(const py::object& annotation, const py::object& input_size, const std::string& resize,
                       bool reference_truncation, double min_overlap, int fill_radius, int num_classes) {
  const HeadSourceOptions options =
      HeadOptions(input_size, resize, reference_truncation, min_overlap, fill_radius, num_classes);
  const FrameAnnotation frame = AnnotationFromPy(annotation);
  Heads heads;
  {
    py::gil_scoped_release release;
    HeadSourceSpec spec;
    spec.kind = HeadSourceSpec::Kind::kOracle;
    HeadRequest request;
    request.annotation = &frame;
    heads = MakeHeadSource(spec, options)->Produce(request);
  }
  return HeadsToPy(std::move(heads));
}

py::list DecodePy(const py::object& heads_py, long long frame_index,
                  std::optional<double> candidates_min_score, const py::kwargs& kwargs) {
  const FrameInferOptions options = InferOptionsFromKwargs(kwargs, kDecodeOptions, "decode");
  const Heads heads = HeadsFromPy(heads_py);
  std::vector<Detection> detections;
  {
    py::gil_scoped_release release;
    Decoder decoder(options.decode);
    if (candidates_min_score) {
      detections =
          decoder.DecodeCandidates(heads, *candidates_min_score, static_cast<std::uint64_t>(frame_index));
    } else {
      detections = decoder.Decode(heads, static_cast<std::uint64_t>(frame_index)).detections;
    }
  }
  py::list out;
  for (const Detection& d : detections) out.append(DetectionToPy(d));
  return out;
}

// The depth argument as a view into the numpy array (kept alive by `holder`).
DepthImageView DepthView(const py::object& depth,
                         py::array_t<float, py::array::c_style | py::array::forcecast>* holder) {
  if (depth.is_none()) return {};
  *holder = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(depth);
  if (!*holder || holder->ndim() != 2)
    throw py::value_error("depth: expected a float32 array of shape (H, W)");
  return DepthImageView{static_cast<int>(holder->shape(1)), static_cast<int>(holder->shape(0)),
                        holder->data()};
}

// The frame solve_pose works in: the annotation if given, else one built from K.
FrameAnnotation PoseFrame(const py::object& annotation, const py::object& k, const py::object& image_size,
                          const py::object& ground_plane, const std::string& category) {
  if (!annotation.is_none()) {
    if (!k.is_none() || !image_size.is_none() || !ground_plane.is_none()) {
      throw py::value_error(
          "solve_pose: give either annotation= or K= (with image_size=, ground_plane=), not both");
    }
    return AnnotationFromPy(annotation);
  }
  if (k.is_none() || image_size.is_none()) {
    throw py::value_error("solve_pose: needs annotation= or K= and image_size=(width, height)");
  }
  FrameAnnotation f;
  const Mat3 km = Mat3FromArray(k, "K");
  f.intrinsics.fx = km(0, 0);
  f.intrinsics.fy = km(1, 1);
  f.intrinsics.cx = km(0, 2);
  f.intrinsics.cy = km(1, 2);
  const auto wh = image_size.cast<std::pair<int, int>>();
  f.intrinsics.width = wh.first;
  f.intrinsics.height = wh.second;
  f.intrinsics.Check("solve_pose", "K");
  if (!ground_plane.is_none()) {
    const auto pn = ground_plane.cast<std::pair<py::object, py::object>>();
    f.ground_plane.point = Vec3FromArray(pn.first, "ground_plane point");
    f.ground_plane.normal = Vec3FromArray(pn.second, "ground_plane normal");
  }
  f.category = category;
  return f;
}

// A detection dict, or an (N, 2) array of pixel points with their vertices.
Detection PoseDetection(const py::object& detection, const py::object& vertex_indices,
                        const py::object& relative_dims) {
  if (py::isinstance<py::dict>(detection)) {
    if (!vertex_indices.is_none() || !relative_dims.is_none()) {
      throw py::value_error(
          "solve_pose: vertex_indices= and relative_dims= are for an array of points, "
          "a detection carries its own");
    }
    return DetectionFromPy(detection);
  }
  Detection d;
  d.points = PointsFromArray(detection, "points");
  const size_t n = d.points.size();
  if (!vertex_indices.is_none()) {
    d.point_vertex = vertex_indices.cast<std::vector<int>>();
    if (d.point_vertex.size() != n) throw py::value_error("solve_pose: one vertex index per point expected");
  } else if (n == kNumVertices) {
    for (int j = 0; j < kNumVertices; ++j) d.point_vertex.push_back(j);
  } else if (n == 2 * kNumVertices) {
    for (int j = 0; j < kNumVertices; ++j) d.point_vertex.insert(d.point_vertex.end(), {j, j});
  } else {
    throw py::value_error(
        "solve_pose: vertex_indices= is required unless there are 8 points (vertices 0..7) or "
        "16 (Disp.+Heatmap order d0, h0, d1, h1, ...)");
  }
  for (int v : d.point_vertex) {
    if (v < 0 || v >= kNumVertices) throw py::value_error("solve_pose: vertex indices must be in 0..7");
  }
  if (!relative_dims.is_none()) d.obj_scale = Vec3FromArray(relative_dims, "relative_dims");
  // The per-vertex mean of the points stands in for the displacement keypoints
  // (used to pick the nearest ground-truth target).
  std::array<int, kNumVertices> count{};
  for (size_t i = 0; i < n; ++i) {
    const int v = d.point_vertex[i];
    if (IsInvalidKeypoint(d.points[i])) continue;
    d.kps_displacement_mean[static_cast<size_t>(v)] += d.points[i];
    ++count[static_cast<size_t>(v)];
  }
  for (int j = 0; j < kNumVertices; ++j) {
    if (count[static_cast<size_t>(j)] > 0)
      d.kps_displacement_mean[static_cast<size_t>(j)] /= count[static_cast<size_t>(j)];
    d.kps_heatmap_mean[static_cast<size_t>(j)] = Vec2(kInvalidKeypoint, kInvalidKeypoint);
  }
  return d;
}

py::dict SolvePose(const py::object& detection, const py::object& annotation, const py::object& k,
                   const py::object& image_size, const py::object& ground_plane, const std::string& category,
                   const py::object& depth, const py::object& vertex_indices, const py::object& relative_dims,
                   const py::kwargs& kwargs) {
  const FrameInferOptions options =
      InferOptionsFromKwargs(kwargs, kPoseOptions | kScaleOptions, "solve_pose");
  options.Check();
  const FrameAnnotation frame = PoseFrame(annotation, k, image_size, ground_plane, category);
  if (options.scale == ScaleMethod::kPlane && annotation.is_none() && ground_plane.is_none()) {
    throw py::value_error(
        "solve_pose: scale='plane' (the default) needs ground_plane=(point, normal) or "
        "annotation=; pass scale='none' for the unit-height box");
  }
  if (options.scale == ScaleMethod::kDepth && depth.is_none()) {
    throw py::value_error("solve_pose: scale='depth' needs depth= (float32 (H, W), metres along z)");
  }
  const Detection d = PoseDetection(detection, vertex_indices, relative_dims);
  py::array_t<float, py::array::c_style | py::array::forcecast> holder;
  const DepthImageView view = DepthView(depth, &holder);
  PredictedObject p;
  {
    py::gil_scoped_release release;
    p = PredictObject(d, frame, options, view);
  }
  return PredictionToPy(p);
}

py::dict InferFramePy(const py::object& heads_py, const py::object& annotation, const std::string& dataset,
                      std::optional<long long> frame_index, const py::object& depth,
                      const py::kwargs& kwargs) {
  const FrameInferOptions options =
      InferOptionsFromKwargs(kwargs, kDecodeOptions | kPoseOptions | kScaleOptions, "infer_frame");
  const Heads heads = HeadsFromPy(heads_py);
  const FrameAnnotation frame = AnnotationFromPy(annotation);
  FrameInput input;
  input.dataset = dataset.empty() ? frame.scene : dataset;
  input.frame_index = frame_index ? *frame_index : frame.frame_index;
  py::array_t<float, py::array::c_style | py::array::forcecast> holder;
  input.depth = DepthView(depth, &holder);
  FramePrediction out;
  {
    py::gil_scoped_release release;
    out = InferFrame(heads, frame, options, input);
  }
  return FramePredictionToPy(out);
}

// ---- IoU ----

// A box as (9, 3) keypoints (fitted with FitBox) or {"R", "t", "dims"}.
Box3 BoxFromPy(const py::object& h, const std::string& what) {
  if (py::isinstance<py::dict>(h)) {
    const py::dict d = h.cast<py::dict>();
    for (const char* key : {"R", "t", "dims"}) {
      if (!d.contains(key)) throw py::value_error(what + ": a box dict needs 'R', 't' and 'dims'");
    }
    Box3 b;
    b.target_from_box = Rigid3(Mat3FromArray(d["R"], what + "['R']"), Vec3FromArray(d["t"], what + "['t']"));
    b.dims = Vec3FromArray(d["dims"], what + "['dims']");
    return b;
  }
  const Keypoints3 k = Keypoints3FromArray(h, what);
  for (const Vec3& p : k) {
    if (!p.allFinite()) throw py::value_error(what + ": non-finite keypoint");
  }
  return FitBox(k);
}

Iou3dOptions IouOptions(const std::string& method, double plane_thickness) {
  Iou3dOptions o;
  if (method == "closed_form") {
    o.method = IouVolumeMethod::kClosedForm;
  } else if (method == "qhull") {
    o.method = IouVolumeMethod::kQhull;
  } else {
    throw InputError("iou3d", "method", "closed_form or qhull, got '" + method + "'");
  }
  o.plane_thickness = plane_thickness;
  o.Check();
  return o;
}

py::dict IouResultToPy(const Iou3dResult& r) {
  py::dict d;
  d["iou"] = r.iou;
  d["intersection"] = r.intersection;
  d["volume_a"] = r.volume_a;
  d["volume_b"] = r.volume_b;
  d["status"] = Iou3dStatusName(r.status);
  d["message"] = r.message;
  return d;
}

// ---- Evaluation ----

EvalOptions EvaluationOptions(const std::string& protocol, int rotations, bool mug_symmetry) {
  EvalOptions o = EvalOptions::ForProtocol(ParseProtocol(protocol, "evaluate", "protocol"));
  o.symmetry.rotations = rotations;
  o.symmetry.mugs = mug_symmetry;
  o.Check();
  return o;
}

// Writes the files of `cpsim eval` (report.md, report.json, report.csv,
// records.jsonl) into `out` (created; existing files of those names replaced).
void WriteEvalFiles(const fs::path& out, const EvalReport& report, const std::string& records) {
  fs::create_directories(out);
  WriteFileAtomic(out / "records.jsonl", records);
  WriteReportFiles(out, report);
}

bool IsPathLike(const py::handle& h) {
  return py::isinstance<py::str>(h) || py::isinstance(h, py::module_::import("os").attr("PathLike"));
}

py::dict Evaluate(const py::object& predictions, const py::object& data, const std::string& protocol,
                  int symmetric_rotations, bool mug_symmetry, const py::object& out) {
  const EvalOptions options = EvaluationOptions(protocol, symmetric_rotations, mug_symmetry);
  std::ostringstream records;
  EvalReport report;
  if (IsPathLike(predictions)) {
    if (!IsPathLike(data))
      throw py::type_error("evaluate: with a prediction folder, data must be a dataset or suite path");
    const fs::path pred = predictions.cast<fs::path>(), gt = data.cast<fs::path>();
    py::gil_scoped_release release;
    report = EvaluateStoredPredictions(gt, pred, options, &records);
  } else {
    std::vector<FramePrediction> frames;
    for (const auto& f : predictions) frames.push_back(FramePredictionFromPy(f));
    Evaluator evaluator(options);
    evaluator.SetRecordsOutput(&records);
    if (IsPathLike(data)) {
      const std::vector<DatasetIndex> datasets = OpenDatasets(data.cast<fs::path>());
      py::gil_scoped_release release;
      for (const FramePrediction& f : frames) {
        const DatasetIndex* ds = nullptr;
        for (const auto& d : datasets) {
          if (d.manifest.scene == f.dataset) ds = &d;
        }
        if (ds == nullptr)
          throw InputError("evaluate", "dataset '" + f.dataset + "'", "a dataset of the data folder");
        evaluator.AddFrame(ds->ReadFrame(f.frame_index), f);
      }
    } else {
      std::vector<FrameAnnotation> gt;
      for (const auto& a : data) gt.push_back(AnnotationFromPy(a));
      if (gt.size() != frames.size()) {
        throw py::value_error("evaluate: " + std::to_string(frames.size()) + " predictions but " +
                              std::to_string(gt.size()) + " annotations (one per frame, in the same order)");
      }
      py::gil_scoped_release release;
      for (size_t i = 0; i < gt.size(); ++i) evaluator.AddFrame(gt[i], frames[i]);
    }
    report = evaluator.Finish();
  }
  if (!out.is_none()) WriteEvalFiles(out.cast<fs::path>(), report, records.str());
  py::dict d = JsonToPy(ReportToJson(report)).cast<py::dict>();
  return d;
}

// ---- The module's bindings, one function per group (docs/python.md) ----

// InputError as cpsim.InputError (a ValueError), the version and the head names.
void BindErrorsAndConstants(py::module_& m) {
  m.attr("__version__") = cpsim::kCpsimVersion;
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    }
  });
  m.attr("HEAD_NAMES") = py::make_tuple("hm", "wh", "hps", "reg", "hm_hp", "hp_offset", "scale");
}

// Datasets, annotations and images.
void BindDataset(py::module_& m) {
  py::class_<DatasetIndex>(m, "Dataset",
                           "A cpsim dataset folder (docs/formats.md): frames, annotations, images.")
      .def(py::init([](const fs::path& path) { return OpenDataset(path); }), py::arg("path"))
      .def_property_readonly("root", [](const DatasetIndex& d) { return d.root; })
      .def_property_readonly("scene", [](const DatasetIndex& d) { return d.manifest.scene; })
      .def_property_readonly("category", [](const DatasetIndex& d) { return d.manifest.category; })
      .def_property_readonly("seed", [](const DatasetIndex& d) { return d.manifest.seed; })
      .def_property_readonly(
          "frames", [](const DatasetIndex& d) { return d.frames; }, "Frame indices, ascending.")
      .def_property_readonly("manifest", [](const DatasetIndex& d) { return JsonToPy(ToJson(d.manifest)); })
      .def("__len__", [](const DatasetIndex& d) { return d.frames.size(); })
      .def(
          "annotation", [](const DatasetIndex& d, long long i) { return AnnotationToPy(d.ReadFrame(i)); },
          py::arg("frame_index"), "The frame's annotation as a dict (docs/python.md).")
      .def("rgb", &RgbImage, py::arg("frame_index"), "uint8 (H, W, 3), channels in RGB order.")
      .def("depth", &DepthImage, py::arg("frame_index"),
           "float32 (H, W): metres along the optical axis, inf = background.")
      .def("instance_ids", &InstanceImage, py::arg("frame_index"),
           "uint32 (H, W): instance_id per pixel, 0 = background.")
      .def("normals", &NormalsImage, py::arg("frame_index"), "float32 (H, W, 3): unit normals, camera frame.")
      .def("__repr__", [](const DatasetIndex& d) {
        return "cpsim.Dataset('" + d.root.string() + "', scene='" + d.manifest.scene + "', " +
               std::to_string(d.frames.size()) + " frames)";
      });

  m.def(
      "open_datasets", [](const fs::path& path) { return OpenDatasets(path); }, py::arg("path"),
      "The datasets of a dataset folder or of a suite folder (suite.json order).");
  m.def(
      "read_annotation", [](const fs::path& file) { return AnnotationToPy(ReadFrameAnnotation(file)); },
      py::arg("file"), "A frame annotation file (frames/NNNNNN.json) as a dict.");
  m.def(
      "check_annotation", [](const py::object& a) { return AnnotationToPy(AnnotationFromPy(a)); },
      py::arg("annotation"),
      "Validates an annotation dict (every field, as the readers do) and returns it normalised.");
}

// The oracle training targets.
void BindTargets(py::module_& m) {
  m.def("encode_targets", &EncodeTargets, py::arg("annotation"), py::kw_only(), py::arg("input_size") = 512,
        py::arg("resize") = "letterbox", py::arg("reference_truncation") = false,
        py::arg("min_overlap") = 0.7, py::arg("fill_radius") = 2, py::arg("num_classes") = 1,
        "The oracle training targets (the heads of --heads oracle) of a frame: dict of the 7 heads "
        "(float32, (C, H, W)), 'transform' and 'image_to_input'.");
}

// Decoding.
void BindDecode(py::module_& m) {
  m.def(
      "decode", &DecodePy, py::arg("heads"), py::kw_only(), py::arg("frame_index") = 0,
      py::arg("candidates_min_score") = py::none(),
      "Decodes a head set into detections (list of dicts, image pixels); keyword options as docs/python.md.");
}

// Pose and scale, and the per-frame pipeline.
void BindPose(py::module_& m) {
  m.def("solve_pose", &SolvePose, py::arg("detection"), py::arg("annotation") = py::none(), py::kw_only(),
        py::arg("K") = py::none(), py::arg("image_size") = py::none(), py::arg("ground_plane") = py::none(),
        py::arg("category") = "", py::arg("depth") = py::none(), py::arg("vertex_indices") = py::none(),
        py::arg("relative_dims") = py::none(),
        "PnP or keypoint lifting and scale recovery for one detection; returns the prediction dict.");
  m.def("infer_frame", &InferFramePy, py::arg("heads"), py::arg("annotation"), py::kw_only(),
        py::arg("dataset") = "", py::arg("frame_index") = py::none(), py::arg("depth") = py::none(),
        "The per-frame pipeline (decode, pose, scale) as cpsim infer runs it; returns the frame's prediction "
        "dict.");
}

// Prediction folders.
void BindPredictions(py::module_& m) {
  m.def(
      "read_predictions",
      [](const fs::path& dir) {
        py::list out;
        for (const FramePrediction& f : ReadPredictions(dir)) out.append(FramePredictionToPy(f));
        return out;
      },
      py::arg("folder"), "A prediction folder's predictions.jsonl as a list of frame dicts.");
  m.def(
      "write_predictions",
      [](const fs::path& dir, const py::list& frames, const py::object& info) {
        std::vector<FramePrediction> f;
        for (const auto& x : frames) f.push_back(FramePredictionFromPy(x));
        PredictionMeta meta;
        if (!info.is_none()) {
          const Json j = PyToJson(info, "info");
          meta.info = OrderedJson::parse(j.dump());
        }
        WritePredictions(dir, meta, f);
      },
      py::arg("folder"), py::arg("frames"), py::arg("info") = py::none(),
      "Writes meta.json and predictions.jsonl (readable by cpsim eval).");
}

// 3D IoU.
void BindIou(py::module_& m) {
  m.def(
      "iou3d",
      [](const py::object& a, const py::object& b, const std::string& method, double thickness) {
        const Iou3dOptions o = IouOptions(method, thickness);
        return IouResultToPy(Iou3d(BoxFromPy(a, "box_a"), BoxFromPy(b, "box_b"), o));
      },
      py::arg("box_a"), py::arg("box_b"), py::kw_only(), py::arg("method") = "closed_form",
      py::arg("plane_thickness") = 1e-6,
      "3D IoU of two oriented boxes ((9, 3) keypoints or {'R', 't', 'dims'}): dict iou, intersection, "
      "volumes, status, message.");
  m.def(
      "symmetric_iou3d",
      [](const py::object& pred, const py::object& gt, int rotations, const std::string& method,
         double thickness) {
        const Iou3dOptions o = IouOptions(method, thickness);
        if (rotations < 1) throw py::value_error("symmetric_iou3d: rotations must be >= 1");
        const SymmetricIouResult r =
            SymmetricIou3d(BoxFromPy(pred, "pred"), BoxFromPy(gt, "gt"), rotations, o);
        py::dict d = IouResultToPy(r.best);
        d["best_index"] = r.best_index;
        d["best_angle_rad"] = r.best_angle_rad;
        d["best_box"] = ToArray(r.best_box.Keypoints());
        return d;
      },
      py::arg("pred"), py::arg("gt"), py::kw_only(), py::arg("rotations") = 100,
      py::arg("method") = "closed_form", py::arg("plane_thickness") = 1e-6,
      "The best IoU over rotations of pred about its up axis by 2 pi i / rotations.");
}

// The evaluation report.
void BindEvaluate(py::module_& m) {
  m.def("evaluate", &Evaluate, py::arg("predictions"), py::arg("data"), py::kw_only(),
        py::arg("protocol") = "centerpose", py::arg("symmetric_rotations") = 100,
        py::arg("mug_symmetry") = true, py::arg("out") = py::none(),
        "The report of cpsim eval as a dict (report.json); out= also writes its files.");
}

}  // namespace
}  // namespace cpsim::py_bind

PYBIND11_MODULE(cpsim, m) {
  using namespace cpsim::py_bind;
  m.doc() =
      "cpsim: CenterPose's pipeline (oracle targets, decoding, PnP, scale recovery, Objectron metrics) "
      "on numpy arrays. docs/python.md.";
  BindErrorsAndConstants(m);
  BindDataset(m);
  BindTargets(m);
  BindDecode(m);
  BindPose(m);
  BindPredictions(m);
  BindIou(m);
  BindEvaluate(m);
}
