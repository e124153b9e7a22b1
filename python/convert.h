// Conversions between the pipeline's C++ types and Python objects for the
// cpsim module (docs/python.md): JSON-shaped values <-> dicts/lists with numpy
// arrays, head sets <-> dicts of float32 arrays, option keywords -> options
// structs.
#pragma once

#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "pipeline/core/annotation.h"
#include "pipeline/core/json_io.h"
#include "pipeline/core/prediction.h"
#include "pipeline/decode/decoder.h"
#include "pipeline/heads/heads.h"
#include "pipeline/infer/frame_infer.h"

namespace cpsim::py_bind {

namespace py = pybind11;

// JSON -> Python: objects become dicts (key order kept), strings/numbers/bools
// their Python values, and a list of numbers (or booleans) becomes a 1-D numpy
// array (float64 if any entry is a float, else int64; bool), a list of such
// lists of equal length a 2-D array. Other lists stay lists.
py::object JsonToPy(const OrderedJson& j);
// Python -> JSON: dicts, lists, tuples, numpy arrays and scalars, str, bool,
// int, float, None. Throws py::type_error naming `where` for anything else.
Json PyToJson(py::handle h, const std::string& where);

// Fixed-size numpy arrays (copies).
py::array_t<double> ToArray(const Vec2& v);
py::array_t<double> ToArray(const Vec3& v);
py::array_t<double> ToArray(const Mat3& m);
py::array_t<double> ToArray(const Box2& b);
template <size_t N>
py::array_t<double> ToArray(const std::array<Vec2, N>& points) {
  py::array_t<double> a({static_cast<py::ssize_t>(N), py::ssize_t{2}});
  auto m = a.mutable_unchecked<2>();
  for (size_t i = 0; i < N; ++i) {
    m(i, 0) = points[i].x();
    m(i, 1) = points[i].y();
  }
  return a;
}
py::array_t<double> ToArray(const std::vector<Vec2>& points);
py::array_t<double> ToArray(const Keypoints3& points);

// An (N, 2) float array -> points; throws py::value_error naming `what`.
std::vector<Vec2> PointsFromArray(py::handle h, const std::string& what);
// A (9, 3) array (Objectron keypoint order) -> keypoints.
Keypoints3 Keypoints3FromArray(py::handle h, const std::string& what);
// A (3,) array.
Vec3 Vec3FromArray(py::handle h, const std::string& what);
// A (3, 3) array.
Mat3 Mat3FromArray(py::handle h, const std::string& what);

// The annotation as a dict: its cpsim-frame JSON (docs/formats.md) with numpy
// arrays, plus "K" (3x3 intrinsic matrix) and, per object, "R" (3x3) and "t"
// (3,) of cam_from_object. Those extras are ignored by AnnotationFromPy.
py::dict AnnotationToPy(const FrameAnnotation& frame);
// Inverse (the extras removed, then FrameAnnotationFromJson: every field validated).
FrameAnnotation AnnotationFromPy(py::handle h);

// A prediction as the dict of its predictions.jsonl line (docs/formats.md), with
// numpy arrays, plus "R" (3x3) of cam_from_object (ignored on input).
py::dict PredictionToPy(const PredictedObject& p);
py::dict FramePredictionToPy(const FramePrediction& f);
FramePrediction FramePredictionFromPy(py::handle h);

// Heads -> {"hm": (C,H,W) float32, ..., "scale": ..., "transform": {...}
// (the cpsim-letterbox JSON), "image_to_input": (2,3) float64}. Moves the
// tensors into the arrays (no copy).
py::dict HeadsToPy(Heads&& heads);
// Inverse; the 7 heads (float32 or castable, (C,H,W)) and "transform" are
// required, "image_to_input" is ignored, any other key is an error. Heads::Check()ed.
Heads HeadsFromPy(py::handle h);

py::dict DetectionToPy(const Detection& d);
// A dict made by DetectionToPy (points, point_vertex, obj_scale and
// kps_displacement_mean are read; score, ct, bbox, kps_heatmap_mean are
// copied into the prediction when present).
Detection DetectionFromPy(py::handle h);

// Keyword options -> pipeline options. Every keyword must be one of the
// documented names of its group (docs/python.md) or py::type_error is thrown.
enum OptionGroups : unsigned { kDecodeOptions = 1, kPoseOptions = 2, kScaleOptions = 4 };
FrameInferOptions InferOptionsFromKwargs(const py::kwargs& kwargs, unsigned groups,
                                         const std::string& function);

}  // namespace cpsim::py_bind
